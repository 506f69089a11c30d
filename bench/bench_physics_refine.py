"""Trained policies played at the training's physics rate and finer (evaluation.physics_refine).

    python bench/bench_physics_refine.py JOB_DIR [JOB_DIR ...] [--refine 1 2] [--json]

For each job folder and each of its policies (best.pt, policy.pt), one play of the whole
clip per refinement, side by side: success (or the frame left at), world / root-relative
MPJPE, residual force as % of body weight, foot skating (the reference's own), and the
deepest frame in the floor with the 95th percentile of the frames. Session 13 ran it over
the 34 policies of session 12's bench jobs (core/training.py IMITATION_EVALUATION_DEFAULTS).
"""
import argparse
import dataclasses
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core.evaluate import evaluate_policy  # noqa: E402
from core.jobs.checkpoint import load_policy  # noqa: E402
from core.training import build_problem, read_config_file  # noqa: E402


def play(job, hum, ref, policy, refine):
    """The metrics of one play at `refine` (and the 95th percentile of the frames' depth, mm)."""
    job = dataclasses.replace(job, evaluation=dataclasses.replace(job.evaluation, physics_refine=refine))
    run, metrics = evaluate_policy(job, hum, ref, policy)
    metrics["ground_penetration_p95_mm"] = round(float(np.percentile(run["penetration"], 95) * 1000), 2)
    return metrics


def cell(m):
    outcome = "success" if m["success"] else f"frame {m['frames_tracked']}"
    return (f"{outcome:>9s} {m['mpjpe_mm']:5.1f}/{m['mpjpe_root_mm']:4.1f} mm "
            f"{100 * m['residual_force_body_weight_ratio']:4.1f}% skate {m['foot_skating_m_s']:.2f}"
            f"({m['ref_foot_skating_m_s']:.2f}) floor {m['ground_penetration_mm']:4.1f} (p95 {m['ground_penetration_p95_mm']:.1f}) mm")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("jobs", nargs="+", help="job folders (config.json and best.pt / policy.pt)")
    p.add_argument("--refine", type=int, nargs="+", default=[1, 2])
    p.add_argument("--json", action="store_true", help="also print the rows as one JSON line")
    args = p.parse_args(argv)
    rows = []
    for job_dir in args.jobs:
        job = read_config_file(os.path.join(job_dir, "config.json"))
        _, hum, ref = build_problem(job)
        for name in ("best.pt", "policy.pt"):
            path = os.path.join(job_dir, name)
            if not os.path.exists(path):
                continue
            policy = load_policy(path)
            plays = {r: play(job, hum, ref, policy, r) for r in args.refine}
            rows.append({"job": job_dir, "policy": name, **{f"refine_{r}": m for r, m in plays.items()}})
            print(f"{os.path.basename(os.path.normpath(job_dir))[-28:]:28s} {name:9s} | "
                  + " | ".join(cell(plays[r]) for r in args.refine), flush=True)
    if args.json:
        print(json.dumps(rows))


if __name__ == "__main__":
    main()
