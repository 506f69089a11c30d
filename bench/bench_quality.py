"""What a user gets from Train RFC after 1, 3, 5 and 10 minutes, clip by clip (issue 13).

Trains each clip of a fixed set with the defaults (or a variant's settings) as
`python -m core train` jobs, and reads what the job measured of itself while training
(`evals.jsonl`, an evaluation every 30 s: core.jobs.evals). At each mark the row is the best
policy evaluated so far, the one Bake would use then: success (the whole clip without a fall,
no frame's mean joint error above 0.3 m), world and root-relative MPJPE, residual force
(mean, as a share of body weight, and peak), foot skating of the simulation and of the
reference itself (same measure), the slip of the feet where they touch (the lowest corner of
each foot's box: core.evaluate.corner_slip; a foot pivoting on its edge moves its ankle,
which the skating figure follows, without sliding), ground penetration, and the samples
trained by then.

Run: .venv/bin/python bench/bench_quality.py [--minutes 10 | --samples N] [--marks 1 3 5 10]
     [--clips 05_06 05_13 90_05 02_01 bandai_walk 35_17 synthetic] [--seeds 0]
     (more runs by name: --clips 35_21 35_25 38_03)
     [--set env.max_tracking_error_m=0.5 ...] [--label NAME] [--threads 2] [--parallel 1]
     [--out DIR] [--json]
A/B: run two of these side by side, each --threads 1 (one core each), with and without a
--set; or --variant A='{"env": {...}}' --variant B='{}' --parallel 2 runs both in one run.
With --samples the budget is samples and --marks are millions of samples: on a machine
shared with other work, variants then compare at equal samples however slow the run.
Needs ../shared/mocap (the synthetic walk alone without it).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)

from core.cli import default_mocap_dir  # noqa: E402
from core.jobs.evals import quality_key, read_evals  # noqa: E402
from core.mocap.synthetic import write_walk_bvh  # noqa: E402

CLIPS = {
    "05_06": ("cmu/amc/05_06.amc", "cmu/asf/08.asf"),
    "05_13": ("cmu/amc/05_13.amc", "cmu/asf/08.asf"),
    "90_05": ("cmu/amc/90_05.amc", "cmu/asf/08.asf"),
    "02_01": ("cmu/amc/02_01.amc", "cmu/asf/12.asf"),  # no 02.asf here; 12 has the same CMU bone set
    "bandai_walk": ("bandai/dataset-2_normal/dataset-2_walk_normal_001.bvh", None),
    "35_17": ("cmu_locomotion/35_17.bvh", None),
    "synthetic": (None, None),
}
"""The issue's fixed set: what --clips runs by default."""
MORE_CLIPS = {
    "35_21": ("cmu_locomotion/35_21.bvh", None),  # runs of the same take set as 35_17
    "35_25": ("cmu_locomotion/35_25.bvh", None),
    "38_03": ("cmu_locomotion/38_03.bvh", None),
}
"""Clips run only when named (--clips 35_21 ...): more runs, to check a setting made on 35_17."""


def clip_files(name, out):
    """(clip path, asf path or None) of a bench clip name."""
    clip, asf = {**CLIPS, **MORE_CLIPS}[name]
    if clip is None:
        return write_walk_bvh(os.path.join(out, "synthetic_walk.bvh"), frames=240), None
    root = default_mocap_dir()
    if not root:
        sys.exit(f"clip {name} needs ../shared/mocap")
    return os.path.join(root, clip), (os.path.join(root, asf) if asf else None)


def merge(base, extra):
    """Nested dict update (extra wins), returning a new dict."""
    out = dict(base)
    for k, v in extra.items():
        out[k] = merge(out.get(k) or {}, v) if isinstance(v, dict) else v
    return out


def parse_set(items):
    """['env.max_tracking_error_m=0.5', ...] -> nested dict (values parsed as JSON when they are)."""
    out = {}
    for item in items or []:
        key, _, text = item.partition("=")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        node = out
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return out


def train(name, seed, settings, args, job_dir):
    """Train one clip into job_dir; returns the wall seconds."""
    clip, asf = clip_files(name, args.out)
    budget = {"samples": args.samples} if args.samples else {"minutes": args.minutes}
    config = merge({"clip": clip, "asf": asf, "seed": seed, "budget": budget,
                    "env": {"num_threads": args.threads}}, settings)
    os.makedirs(job_dir, exist_ok=True)
    path = os.path.join(job_dir, "bench_config.json")
    with open(path, "w") as f:
        json.dump(config, f)
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "core", "train", path, "--job-dir", job_dir, "--quiet"],
                          cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{name}: train failed ({proc.returncode}): {proc.stderr.strip()[-1500:]}")
    return time.perf_counter() - t


def best_by(evals, limit, key="wall_s"):
    """The best evaluation made by `limit` (seconds of training, or samples), or None."""
    seen = [e for e in evals if e[key] <= limit * 1.001 + 1.0]
    return max(seen, key=quality_key) if seen else None


def rows_of(job_dir, name, seed, label, marks, by_samples=False):
    evals = read_evals(job_dir)
    rows = []
    for m in marks:
        e = best_by(evals, 1e6 * m, "samples") if by_samples else best_by(evals, 60 * m)
        if e is not None:
            rows.append({"variant": label, "clip": name, "seed": seed, "minutes": m, **e})
    return rows


def fmt(r):
    ok = "yes" if r["success"] else f"no@{r['frames_tracked']}"
    return (f"{r['variant']:10s} {r['clip']:12s} {r['seed']:4d} {r['minutes']:5g} {r['samples'] / 1e6:7.2f} {ok:>8s} "
            f"{r['mpjpe_mm']:7.0f} {r['mpjpe_root_mm']:6.0f} {100 * r['residual_force_body_weight_ratio']:6.1f} "
            f"{r['residual_force_peak_n']:6.0f} {r['foot_skating_m_s']:6.2f} {r.get('ref_foot_skating_m_s', 0):6.2f} "
            f"{r.get('foot_slip_m_s', float('nan')):6.2f} {r.get('ref_foot_slip_m_s', float('nan')):6.2f} "
            f"{r['ground_penetration_mm']:6.0f}")


HEADER = (f"{'variant':10s} {'clip':12s} {'seed':>4s} {'mark':>5s} {'Msmpl':>7s} {'success':>8s} {'world':>7s} "
          f"{'root':>6s} {'res%BW':>6s} {'peakN':>6s} {'skate':>6s} {'refsk':>6s} {'slip':>6s} {'refsl':>6s} {'pen':>6s}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--samples", type=int, help="budget in samples instead (--marks then in millions of samples)")
    ap.add_argument("--marks", type=float, nargs="+", default=[1, 3, 5, 10])
    ap.add_argument("--clips", nargs="+", default=list(CLIPS), choices=list(CLIPS) + list(MORE_CLIPS))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--set", action="append", help="a job config setting, dotted: env.max_tracking_error_m=0.5")
    ap.add_argument("--variant", action="append", help="NAME=JSON settings of one variant (several: an A/B)")
    ap.add_argument("--label", default="default", help="name of the --set variant in the table")
    ap.add_argument("--threads", type=int, default=2, help="sampling threads (= worker processes) per job")
    ap.add_argument("--parallel", type=int, default=1, help="jobs trained at the same time")
    ap.add_argument("--out", default=None, help="job folders (default: a temporary folder)")
    ap.add_argument("--json", action="store_true", help="also print the rows as one JSON line")
    args = ap.parse_args()
    args.out = args.out or tempfile.mkdtemp(prefix="bench_quality_")
    os.makedirs(args.out, exist_ok=True)
    variants = {args.label: parse_set(args.set)}
    if args.variant:
        variants = {}
        for item in args.variant:
            label, _, text = item.partition("=")
            variants[label] = json.loads(text or "{}")
    top = args.samples / 1e6 if args.samples else args.minutes
    marks = [m for m in args.marks if m <= top + 1e-9]
    runs = [(label, name, seed) for name in args.clips for seed in args.seeds for label in variants]
    budget = f"{args.samples} samples" if args.samples else f"{args.minutes:g} min"
    print(f"# bench_quality: {len(runs)} job(s) of {budget}, {args.threads} thread(s) each, "
          f"{args.parallel} at a time; {os.cpu_count()} CPUs; jobs in {args.out}", flush=True)
    for label, settings in variants.items():
        print(f"# variant {label}: {json.dumps(settings)}", flush=True)

    def one(run):
        label, name, seed = run
        job_dir = os.path.join(args.out, f"{label}-{name}-s{seed}")
        try:
            wall = train(name, seed, variants[label], args, job_dir)
        except RuntimeError as e:
            print(f"# {e}", flush=True)
            return []
        rows = rows_of(job_dir, name, seed, label, marks, by_samples=bool(args.samples))
        for r in rows:
            r["job_wall_s"] = round(wall, 1)
        print("\n".join(fmt(r) for r in rows), flush=True)
        return rows

    print(HEADER, flush=True)
    with ThreadPoolExecutor(args.parallel) as pool:
        results = [r for rows in pool.map(one, runs) for r in rows]
    print("\n" + HEADER)
    for r in sorted(results, key=lambda r: (r["clip"], r["seed"], r["minutes"], r["variant"])):
        print(fmt(r))
    if args.json:
        print(json.dumps(results))


if __name__ == "__main__":
    main()
