"""Evaluations made while a job trains: `evals.jsonl`, and the best policy so far (`best.pt`).

Every `interval_s` seconds of training (and when the budget is reached) the worker plays
the deterministic policy over the whole clip (core.evaluate.evaluate_policy) and appends
one line: iteration, samples, wall_s, the metrics (success, mpjpe_mm, mpjpe_root_mm,
residual_force_body_weight_ratio, foot skating of the simulation and of the reference,
ground penetration, ...) and `best` (this evaluation became the best so far). The best
policy is written to best.pt (policy.pt's format) and its line to best.json before the
line is appended, so a kill in between leaves best.pt and best.json agreeing.

"Best": a success beats a failure, more frames tracked (before a fall or a frame's mean
joint error above 0.3 m) beat fewer, and then the lower
world MPJPE plus 4 mm per percent of body weight carried by the residual force (the ratio
of issue 13's targets, 60 mm and 15 %): a policy that follows the clip on its own muscles
is the better animation, even at a few millimetres more error.
"""
import json
import pathlib

from .checkpoint import save_policy
from .files import BEST, BEST_META, EVALS, read_json, write_json
from .progress import _clean, read_progress, truncate_progress

RESIDUAL_MM_PER_BODY_WEIGHT = 400.0
"""MPJPE-equivalent of a residual force equal to the body weight (4 mm per percent)."""


def quality_key(metrics):
    """Sort key of an evaluation: larger is better (see the module docstring)."""
    cost = metrics["mpjpe_mm"] + RESIDUAL_MM_PER_BODY_WEIGHT * metrics.get("residual_force_body_weight_ratio", 0.0)
    return (bool(metrics["success"]), int(metrics["frames_tracked"]), -cost)


def read_evals(job_dir):
    """All complete evaluation records of a job (a torn last line is skipped)."""
    return read_progress(job_dir, EVALS)


def best_record(job_dir):
    """best.json (the best evaluation so far), or None."""
    return read_json(pathlib.Path(job_dir) / BEST_META)


def truncate_evals(job_dir, last_iteration):
    """Keep the records of iterations <= last_iteration (on resume from that checkpoint)."""
    truncate_progress(job_dir, last_iteration, EVALS)


def clear_evals(job_dir):
    """A new job: no evaluations, no best policy."""
    for name in (EVALS, BEST_META, BEST):
        (pathlib.Path(job_dir) / name).unlink(missing_ok=True)


class EvalLog:
    """Decides when to evaluate and keeps the best policy of a job directory.

    evaluate: policy (obs -> mean action) -> metrics dict (core.evaluate.metrics_of's keys).
    interval_s: seconds of training between evaluations (0: only at the end).
    key: metrics -> sort key, larger is better (quality_key; a motion synthesizer's is
    core.synthesis.gait_eval.gait_quality_key).
    """

    def __init__(self, job_dir, evaluate, interval_s=30.0, key=quality_key):
        self.job_dir = pathlib.Path(job_dir)
        self.evaluate, self.interval_s, self.key = evaluate, float(interval_s), key
        done = read_evals(job_dir)
        self.last_wall_s = done[-1]["wall_s"] if done else None
        best = best_record(job_dir)
        self.best_key = key(best) if best else None
        self.succeeded = bool(best and best.get("success"))
        """Whether an evaluation so far played the clip whole (Budget.max_minutes)."""

    def due(self, wall_s, final=False, overtime=False):
        """Whether to evaluate after an iteration ending at wall_s seconds of training: the
        first iteration (a job is usable from then on), every interval_s, and the last.
        overtime: the job trains past its minutes only because no evaluation has played its
        clip whole (Budget.max_minutes); with interval 0 (only at the end) it evaluates after
        every iteration then, or it would never see the clip played."""
        if final or self.last_wall_s is None or overtime and self.interval_s == 0:
            return True
        return self.interval_s > 0 and wall_s - self.last_wall_s >= self.interval_s

    def run(self, ppo, iteration, samples, wall_s, extra=None):
        """Evaluate ppo's mean policy now; returns the record appended to evals.jsonl (with
        the fields of `extra`, e.g. the residual weight the policy was trained at)."""
        from ..ppo.inference import InferencePolicy

        metrics = self.evaluate(InferencePolicy.from_ppo(ppo))
        record = _clean({"iteration": iteration, "samples": samples, "wall_s": wall_s, **metrics, **(extra or {})})
        key = self.key(record)
        record["best"] = self.best_key is None or key > self.best_key
        self.succeeded = self.succeeded or bool(record.get("success"))
        if record["best"]:
            self.best_key = key
            save_policy(self.job_dir, ppo, {"iteration": iteration, "samples": samples}, name=BEST, meta_name=None)
            write_json(self.job_dir / BEST_META, record)
        line = json.dumps(record, sort_keys=True, allow_nan=False) + "\n"
        with open(self.job_dir / EVALS, "a") as f:
            f.write(line)
        self.last_wall_s = wall_s
        return record
