"""Evaluations a dual-policy job makes of itself while it trains: how its synthesis walks.

    figures = run_figures(synthesize(synth, 120, seed=0))      # what `synthesize --json` prints
    evaluate = gait_evaluator(job, problem, GaitEvaluationConfig(seconds=120))
    metrics = evaluate(policy)     # policy -> figures of one synthesis with it (falls, speed...)

An imitation job keeps the policy that tracks its clip best (core.jobs.evals); a motion
synthesizer has no clip to track, so its best policy is the one whose synthesis falls least
(then: the one leaning least on residual force and skating least, gait_quality_key). PPO does not improve a synthesizer
monotonically: the bundled model's control policy fell 81 times over seeds 5-9 x 600 s at
5.75 M samples and 132 times at 7.77 M (session 9), so the job keeps best.pt, and synthesis
plays it (core.synthesis.synthesize.load_synthesizer, through core.jobs.policy_file).

The evaluation samples actions from the policy (its fixed std) and steers the forecasts
toward the data's speed (core.synthesis.steering, with its run guard), as synthesis does by default,
with a fixed seed: every evaluation of a job sees the same forecasts' random streams, so two
policies are compared on the same draws. Falls are counts of rare events: a 120 s play tells
a policy that falls every 10 s from one that falls every 30 s, not finer.

`evaluation.seeds` plays several seeds (each `seconds`) and pools them (pooled_figures): a
synthesizer that can run is judged from a run start as well as a walk start (the bundled
set: seed 0 starts from a walk, seed 1 from a run), so its best policy and its residual
curriculum (reward.w_residual_max, core.jobs.curriculum) see the runs' residual force too.
"""
import dataclasses
import math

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
    seeds: tuple[int, ...] | None = None
    """Seeds to play, `seconds` each, pooled (pooled_figures); None: [seed]."""

    def __post_init__(self):
        super().__post_init__()
        if not self.seconds > 0:
            raise ConfigError(f"evaluation.seconds must be > 0, got {self.seconds!r}")
        if self.seeds is not None:
            if not (isinstance(self.seeds, (list, tuple)) and self.seeds
                    and all(isinstance(s, int) and not isinstance(s, bool) for s in self.seeds)):
                raise ConfigError(f"evaluation.seeds must be a non-empty list of whole numbers, got {self.seeds!r}")
            self.seeds = tuple(self.seeds)

    def played_seeds(self):
        """The seeds one evaluation plays."""
        return [self.seed] if self.seeds is None else list(self.seeds)


def run_figures(run, mass_kg=None, humanoid=None):
    """A synthesis result (synthesize()) -> its figures: falls (and what kind), runs the run
    guard slowed to a walk (core.synthesis.run_guard), residual force
    (mean magnitude, N; with `mass_kg`, the humanoid's, also as a fraction of its weight), the
    gait (core.synthesis.gait: speed m/s, turning rad/s, skating m/s, stance %; with the
    `humanoid` it was played on, the feet's slip m/s), speed against the wall clock, distance
    travelled (m, |dx| + |dy|)."""
    from ..evaluate import GRAVITY, residual_magnitudes
    from .gait import gait_figures

    seconds = (run["qpos"].shape[0] - 1) / run["fps"]
    residual = float(residual_magnitudes(run).mean())
    weight = {} if mass_kg is None else {"residual_force_body_weight_ratio": round(residual / (mass_kg * GRAVITY), 4)}
    return {"seconds": round(seconds, 3), "frames": int(run["qpos"].shape[0]), "falls": int(run["falls"]),
            "flights": int(run["flights"]), "blowups": int(run["blowups"]), "run_guards": int(run.get("run_guards", 0)),
            "residual_force_mean_n": round(residual, 1), **weight,
            **{k: round(v, 3) for k, v in gait_figures(run, humanoid).items()},
            "wall_s": round(run["wall_s"], 2), "realtime_factor": round(run["realtime_factor"], 1),
            "distance_m": round(float(abs(run["qpos"][-1, :2] - run["qpos"][0, :2]).sum()), 2)}


SUMMED_FIGURES = ("seconds", "frames", "falls", "flights", "blowups", "run_guards", "wall_s", "distance_m")
"""Figures of several plays that add up; the others are averaged over the plays."""


def pooled_figures(figures, seeds):
    """run_figures of plays of equal length with `seeds` -> one record: counts and times
    summed, rates and shares averaged; `success` (no fall in any play: what the residual
    curriculum asks of a synthesizer before it pushes), `seeds`, and per seed its falls,
    residual force (N) and running share (`per_seed`)."""
    pooled = {}
    for key in figures[0]:
        values = [f[key] for f in figures]
        total = sum(values)
        pooled[key] = round(total, 3) if key in SUMMED_FIGURES else round(total / len(values), 4)
    pooled["realtime_factor"] = round(pooled["seconds"] / pooled["wall_s"], 1) if pooled["wall_s"] > 0 else 0.0
    pooled["success"] = pooled["falls"] == 0
    pooled["seeds"] = list(seeds)
    pooled["per_seed"] = [{"seed": s, "falls": f["falls"], "residual_force_mean_n": f["residual_force_mean_n"],
                           "running_pct": f["running_pct"]} for s, f in zip(seeds, figures)]
    return pooled


SKATING_PCT_PER_M_S = 100.0
"""Percent of body weight in residual force that one m/s of foot skating costs in
gait_quality_key: 0.01 m/s less skating is worth 1 % more force, as sliding feet show in the
animation and the force does not. Session 23 kept, by hand, the bundled model's last policy
(its own evaluation: 18.0 %, skating 0.422 m/s) over the key's choice, iteration 622 (17.6 %,
0.428); the key makes that choice itself from 64 on."""


def gait_quality_key(metrics):
    """Sort key of a dual job's evaluation (larger is better): fewer falls, then the lower
    cost, residual force in percent of body weight + SKATING_PCT_PER_M_S x foot skating (m/s).
    A record without those figures (written before they were measured) costs infinitely."""
    force, skating = metrics.get("residual_force_body_weight_ratio"), metrics.get("foot_skating_m_s")
    cost = math.inf if force is None or skating is None else 100.0 * float(force) + SKATING_PCT_PER_M_S * float(skating)
    return (-int(metrics["falls"]), -cost)


def gait_evaluator(job, problem, config):
    """policy (InferencePolicy) -> pooled_figures of `config.seconds` of synthesis with it
    from each of the config's seeds."""
    from .synthesize import Synthesizer, steering_for, synthesize

    steering = steering_for(problem)  # as synthesis plays it by default
    seeds, mass = config.played_seeds(), problem.humanoid.mass_kg

    def evaluate(policy):
        synth = Synthesizer(job, problem, policy, steering)
        return pooled_figures([run_figures(synthesize(synth, config.seconds, seed=s), mass, problem.humanoid)
                               for s in seeds], seeds)

    return evaluate
