"""Synthesis speed and stability of a dual-policy job: simulated seconds per wall second on
one core, falls over a long run, and how much the motion varies with the seed.

    .venv/bin/python bench/bench_synthesis.py --job-dir DUAL_JOB [--seconds 600] [--seeds 0 1] [--data]

--data adds the gait of the clips the synthesizer learned from, on the same ruler (core gait).
"""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from core.evaluate import residual_magnitudes  # noqa: E402
from core.synthesis.gait import gait_figures  # noqa: E402
from core.synthesis.synthesize import synthesize  # noqa: E402


def _gait_line(g):
    return (f"speed {g['speed_m_s']:.2f} m/s, net turning {g['net_turn_rad_s']:+.2f} rad/s "
            f"(median |yaw rate| {g['yaw_rate_rad_s']:.2f}), foot skating {g['foot_skating_m_s']:.2f} m/s, "
            f"stance left {g['stance_left_pct']:.0f} % / right {g['stance_right_pct']:.0f} %")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--job-dir", required=True, help="a train-dual job directory")
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--data", action="store_true", help="also the gait of the clips it learned from (core gait)")
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    runs = []
    print(f"job {args.job_dir}; {args.seconds:g} s per seed; 1 env, 1 thread; load average {os.getloadavg()[0]:.2f}")
    for seed in args.seeds:
        t0 = time.perf_counter()
        run = synthesize(args.job_dir, args.seconds, seed)
        total = time.perf_counter() - t0
        runs.append(run)
        travel = float(np.linalg.norm(np.diff(run["qpos"][:, :2], axis=0), axis=1).sum())
        print(f"seed {seed}: {run['qpos'].shape[0]} frames, falls {run['falls']} "
              f"(of them {run['flights']} flights off the ground, {run['blowups']} blow-ups), "
              f"{run['realtime_factor']:.1f}x real time on one core (stepping {run['wall_s']:.1f} s, "
              f"with setup {total:.1f} s), travelled {travel:.1f} m, "
              f"mean residual force {residual_magnitudes(run).mean():.0f} N")
        gait = gait_figures(run)
        print(f"  gait: {_gait_line(gait)}")
    if args.data:
        from core.commands.gait import measure, model_clips

        rows, pooled = measure(model_clips(args.job_dir))
        print(f"data ({pooled['clips']} clips the synthesizer learned from, pooled by length, same ruler): "
              f"{_gait_line(pooled)}")
        for f in ("speed_m_s", "net_turn_rad_s", "foot_skating_m_s"):
            print(f"  per clip {f}: {min(r[f] for r in rows):.2f} to {max(r[f] for r in rows):.2f}")
    if len(runs) > 1:
        a, b = runs[0]["qpos"][:, 7:], runs[1]["qpos"][:, 7:]
        print(f"seed variation: mean |joint angle difference| between seeds {args.seeds[0]} and {args.seeds[1]}: "
              f"{np.abs(a - b).mean():.3f} rad")


if __name__ == "__main__":
    main()
