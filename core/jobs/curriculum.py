"""A residual-force curriculum driven by the job's own evaluations (`reward.w_residual_max`).

    curriculum = ResidualCurriculum(low=0.15, high=0.45, step=0.05, target=0.15)
    curriculum.replay(read_evals(job_dir))   # on resume: the weight the evaluations led to
    sampler.collect(ppo, T, controls=curriculum.controls())
    curriculum.after_eval(metrics)           # played whole leaning on > target: +step; else -step

Each evaluation plays the deterministic policy over the whole clip (core.jobs.evals). After
one that plays it whole with the residual force carrying more than `target` of the body's
weight (on average), the residual regularizer's weight goes up by `step` (at most `high`);
after one that falls, or that needs no more than `target`, it comes down by `step` (at least
`low`). So the policy learns the clip with the residual force's help first, and is then
pushed to carry the motion on its own muscles only as far as it keeps playing the clip and
only while it leans on the force more than the target (15 %: issue 13's). A fixed ramp
pushed too early on the clips that are learned late (05_06 left the clip at frame 117 with a
ramp from 0.15 to 0.45 over the first 0.64 M samples, where the constant weight plays it
whole); one without the target kept pushing a clip already under it (05_13: 9 % of body
weight at 76 mm world MPJPE, against 13 % at 59 mm with the constant weight).

It also switches the exploration of the residual force (env.residual_log_std_played): wide
until the first evaluation that plays the clip whole, the policy's own from then on. Wide, a
policy finds the push that carries it through a clip's hard part sooner (05_06's leap);
kept wide, it goes on leaning on the force (40 % of body weight at 10 minutes, README).

The weight and the switch are functions of the evaluations in evals.jsonl, so a resumed job
recomputes them (nothing else to save), and every evaluation records the weight it was
trained at. The workers get both with the policy's weights each iteration
(core.sampling.worker; the log std is a buffer of the policy's state_dict).
"""
import dataclasses

from ..config_util import ConfigError


def check_has_evaluations(reward, evaluation):
    """ConfigError when a job's reward asks for the curriculum (reward.w_residual_max) but its
    evaluation section has none to move it with (evaluation.interval_s 0)."""
    if reward.w_residual_max is not None and not evaluation.interval_s > 0:
        raise ConfigError("reward.w_residual_max moves the residual weight after each evaluation: "
                          "it needs evaluation.interval_s > 0")


@dataclasses.dataclass
class ResidualCurriculum:
    """The residual term's weight, moved by `step` after each evaluation within [low, high],
    up while the clip plays whole on more than `target` (fraction of body weight) of residual force."""

    low: float
    high: float
    step: float
    target: float = 0.0
    weight: float = None
    played_log_std: list = None
    """(act_dim,) the policy's log std from the first evaluation that plays the clip whole on
    (env.residual_log_std_played); None: the policy's own throughout."""
    played: bool = False
    """Whether an evaluation has played the clip whole."""

    def __post_init__(self):
        if self.weight is None:
            self.weight = self.low

    @classmethod
    def of_reward(cls, reward, played_log_std=None):
        """The curriculum of a RewardConfig (and the log std to switch to once the clip plays),
        or None when it has neither a w_residual_max nor a played_log_std."""
        if reward.w_residual_max is None and played_log_std is None:
            return None
        high = reward.w_residual if reward.w_residual_max is None else reward.w_residual_max
        return cls(low=reward.w_residual, high=high, step=reward.residual_step, target=reward.residual_target,
                   played_log_std=None if played_log_std is None else [float(v) for v in played_log_std])

    def after_eval(self, metrics):
        """Move the weight after an evaluation (its metrics: `success`,
        `residual_force_body_weight_ratio`); returns the new weight."""
        self.played = self.played or bool(metrics.get("success"))
        leaning = metrics.get("residual_force_body_weight_ratio", 0.0) > self.target
        move = self.step if metrics.get("success") and leaning else -self.step
        self.weight = round(min(self.high, max(self.low, self.weight + move)), 6)
        return self.weight

    def replay(self, records):
        """The weight after the evaluation records (evals.jsonl's lines, in order) of a job."""
        self.weight, self.played = self.low, False
        for record in records:
            self.after_eval(record)
        return self.weight

    def controls(self):
        """What the sampling workers set on their envs (ImitationEnv.set_controls)."""
        return {"residual_weight": self.weight}

    def log_std(self):
        """(act_dim,) the log std the policy explores with now, or None: its own."""
        return self.played_log_std if self.played else None
