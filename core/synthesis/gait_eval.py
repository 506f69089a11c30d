"""Evaluations a dual-policy job makes of itself while it trains: how its synthesis walks.

    figures = run_figures(synthesize(synth, 120, seed=0))      # what `synthesize --json` prints
    evaluate = gait_evaluator(job, problem, GaitEvaluationConfig(seconds=120))
    metrics = evaluate(policy)     # policy -> figures of one synthesis with it (falls, speed...)

An imitation job keeps the policy that tracks its clip best (core.jobs.evals); a motion
synthesizer has no clip to track, so its best policy is the one whose synthesis falls least
(then: the one leaning least on residual force). PPO does not improve a synthesizer
monotonically: the bundled model's control policy fell 81 times over seeds 5-9 x 600 s at
5.75 M samples and 132 times at 7.77 M (session 9), so the job keeps best.pt, and synthesis
plays it (core.synthesis.synthesize.load_synthesizer, through core.jobs.policy_file).

The evaluation samples actions from the policy (its fixed std) and steers the forecasts
toward the data's speed (core.synthesis.steering), as synthesis does by default,
with a fixed seed: every evaluation of a job sees the same forecasts' random streams, so two
policies are compared on the same draws. Falls are counts of rare events: a 120 s play tells
a policy that falls every 10 s from one that falls every 30 s, not finer.
"""
import dataclasses

from ..config_util import ConfigError
from ..training import EvaluationConfig


@dataclasses.dataclass
class GaitEvaluationConfig(EvaluationConfig):
    """A dual job's `evaluation` section (not part of what a resume must keep): an imitation
    job's (interval_s, checked there), with how much synthesis one evaluation plays."""

    interval_s: float = 300.0
    """Seconds of training between two evaluations (0: only after the first and the last
    iteration). One costs `seconds` / 15 or so on one core (synthesis runs ~15x real time)."""
    seconds: float = 120.0
    """Simulated seconds of synthesis per evaluation."""
    seed: int = 0
    """Seed of the evaluation's synthesis (forecasts, action noise, restarts)."""

    def __post_init__(self):
        super().__post_init__()
        if not self.seconds > 0:
            raise ConfigError(f"evaluation.seconds must be > 0, got {self.seconds!r}")


def run_figures(run):
    """A synthesis result (synthesize()) -> its figures: falls (and what kind), residual force
    (mean magnitude, N), the gait (core.synthesis.gait: speed m/s, turning rad/s, skating m/s,
    stance %), speed against the wall clock, distance travelled (m, |dx| + |dy|)."""
    from ..evaluate import residual_magnitudes
    from .gait import gait_figures

    seconds = (run["qpos"].shape[0] - 1) / run["fps"]
    return {"seconds": round(seconds, 3), "frames": int(run["qpos"].shape[0]), "falls": int(run["falls"]),
            "flights": int(run["flights"]), "blowups": int(run["blowups"]),
            "residual_force_mean_n": round(float(residual_magnitudes(run).mean()), 1),
            **{k: round(v, 3) for k, v in gait_figures(run).items()},
            "wall_s": round(run["wall_s"], 2), "realtime_factor": round(run["realtime_factor"], 1),
            "distance_m": round(float(abs(run["qpos"][-1, :2] - run["qpos"][0, :2]).sum()), 2)}


def gait_quality_key(metrics):
    """Sort key of a dual job's evaluation (larger is better): fewer falls, then less residual force."""
    return (-int(metrics["falls"]), -float(metrics["residual_force_mean_n"]))


def gait_evaluator(job, problem, config):
    """policy (InferencePolicy) -> run_figures of `config.seconds` of synthesis with it."""
    from .synthesize import Synthesizer, steering_for, synthesize

    steering = steering_for(problem)  # as synthesis plays it by default

    def evaluate(policy):
        return run_figures(synthesize(Synthesizer(job, problem, policy, steering), config.seconds, seed=config.seed))

    return evaluate
