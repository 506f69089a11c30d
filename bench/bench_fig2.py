"""The paper's Fig. 2 at small scale: DeepMimic baseline (off) against RFC-Implicit and RFC-Explicit.

Trains each mode on the same clip with the same seed and the same sample budget, one after
another, as `python -m core train` subprocesses into job directories (a temporary directory
unless --job-root), then reads each progress.jsonl and prints the imitation return (the
return without the residual-force term, as in the paper's Fig. 2) against samples, the
ratio of each RFC mode's final return (mean of the last 3 iterations) to the baseline's, and
`python -m core evaluate DIR --json` (MPJPE, success) of each final policy.

The paper's claim: both RFC modes learn faster and end higher than the baseline. Small
budgets on a shared 2-core machine say little about where the curves end; raise --samples.

Run: .venv/bin/python bench/bench_fig2.py [--samples 81920 | --minutes M] [--clip FILE --asf ASF]
     [--seed 0] [--threads 2] [--modes off implicit explicit] [--job-root DIR] [--rows 10]
Default: 20 PPO iterations of 4,096 samples per mode, ~1 min each here.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)

from core.cli import default_mocap_dir  # noqa: E402
from core.jobs import read_progress  # noqa: E402

LAST = 3
"""Iterations averaged for the final return."""


def train(mode, args, job_dir):
    cmd = [sys.executable, "-m", "core", "train", "--clip", args.clip, "--job-dir", job_dir, "--mode", mode,
           "--seed", str(args.seed), "--threads", str(args.threads), "--quiet"]
    if args.asf:
        cmd += ["--asf", args.asf]
    cmd += ["--minutes", str(args.minutes)] if args.minutes else ["--samples", str(args.samples)]
    t = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"train --mode {mode} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return time.perf_counter() - t


def evaluate(job_dir):
    proc = subprocess.run([sys.executable, "-m", "core", "evaluate", job_dir, "--json"], cwd=ROOT,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        return {"error": proc.stderr.strip()[-300:]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def final(records, key="imitation_return"):
    vals = [r[key] for r in records[-LAST:] if r.get(key) is not None]
    return sum(vals) / len(vals) if vals else None


def fmt(v, spec="8.2f", width=8):
    return format(v, spec) if v is not None else "-".rjust(width)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--clip", help="motion file (default CMU 05_06.amc, ballet)")
    p.add_argument("--asf", help="ASF of an .amc clip (default 08.asf, the paper's subject)")
    p.add_argument("--samples", type=int, default=81920, help="sample budget per mode (default 20 x 4096)")
    p.add_argument("--minutes", type=float, help="a time budget per mode instead (modes then differ in samples)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2, help="simulation threads of each training (default 2)")
    p.add_argument("--modes", nargs="+", default=["off", "implicit", "explicit"],
                   choices=["off", "implicit", "explicit"])
    p.add_argument("--job-root", help="keep the job directories here (default: a temporary directory)")
    p.add_argument("--rows", type=int, default=10, help="rows of the return-vs-samples table")
    args = p.parse_args()
    if args.clip is None:
        root = default_mocap_dir()
        if root is None:
            sys.exit("no ../shared/mocap (or $RFC_MOCAP): pass --clip")
        args.clip = os.path.join(root, "cmu", "amc", "05_06.amc")
        args.asf = args.asf or os.path.join(root, "cmu", "asf", "08.asf")
    args.clip = os.path.abspath(args.clip)
    args.asf = os.path.abspath(args.asf) if args.asf else None

    tmp = None if args.job_root else tempfile.TemporaryDirectory(prefix="bench_fig2_")
    job_root = args.job_root or tmp.name
    budget = f"{args.minutes:g} min" if args.minutes else f"{args.samples} samples"
    print(f"clip {os.path.basename(args.clip)}"
          f"{' on ' + os.path.basename(args.asf) if args.asf else ''}, seed {args.seed}, budget {budget} per mode, "
          f"PPO preset 'fast', {args.threads} thread(s); {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
    progress, wall, metrics = {}, {}, {}
    try:
        for mode in args.modes:
            job = os.path.join(job_root, mode)
            wall[mode] = train(mode, args, job)
            progress[mode] = read_progress(job)
            metrics[mode] = evaluate(job)
            with np.load(os.path.join(job, "reference.npz")) as z:
                metrics[mode]["clip_frames"] = int(z["qpos"].shape[0])
            print(f"  {mode:9s} trained: {len(progress[mode])} iterations, {progress[mode][-1]['samples']} samples, "
                  f"{wall[mode]:.0f} s wall (incl. setup)", flush=True)
    finally:
        if tmp is not None:
            tmp.cleanup()
    print(f"load average {os.getloadavg()[0]:.2f} at the end (the machine is shared: wall times and, with a time "
          f"budget, the samples reached move with its load; a sample budget keeps the curves comparable)")

    # Return against samples: rows at evenly spaced iterations of the longest run.
    modes = args.modes
    longest = max(len(progress[m]) for m in modes)
    rows = sorted({round(i * (longest - 1) / max(args.rows - 1, 1)) for i in range(args.rows)})
    print("\nimitation return (mean over episodes finished in the iteration) against samples:")
    print(f"{'iter':>4} {'samples':>8} | " + " ".join(f"{m:>9}" for m in modes))
    for i in rows:
        samples = next(progress[m][i]["samples"] for m in modes if i < len(progress[m]))
        cells = [fmt(progress[m][i].get("imitation_return"), "9.2f", 9) if i < len(progress[m]) else "-".rjust(9)
                 for m in modes]
        print(f"{i + 1:4d} {samples:8d} | " + " ".join(cells))

    print(f"\nfinal (mean of the last {LAST} iterations), and the deterministic policy played from frame 0:")
    print(f"{'mode':9s} {'return':>8} {'/ off':>6} {'ep len':>7} {'resid N':>8} | {'MPJPE mm':>9} {'success':>7} "
          f"{'frames':>11}")
    base = final(progress["off"]) if "off" in progress else None
    for m in modes:
        ret = final(progress[m])
        ratio = ret / base if (ret is not None and base) else None
        ev = metrics[m]
        if "error" in ev:
            tail = f"evaluate failed: {ev['error']}"
        else:
            tail = f"{ev['mpjpe_mm']:9.1f} {str(ev['success']):>7} {ev['frames']:>5}/{ev['clip_frames']:<5}"
        print(f"{m:9s} {fmt(ret)} {fmt(ratio, '6.2f', 6)} {fmt(final(progress[m], 'episode_len'), '7.1f', 7)} "
              f"{fmt(final(progress[m], 'residual_force_mean'), '8.1f')} | {tail}")
    print("(frames: 30 Hz frames played before the fall (or the end) / the clip's; resid N: mean residual "
          "force per step during training; MPJPE over the frames played)")


if __name__ == "__main__":
    main()
