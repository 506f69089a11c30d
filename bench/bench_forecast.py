"""Table 1 on our data: train CVAE, ERD and acLSTM for a small equal budget on the Bandai
locomotion clips (training split) and compare their 2 s forecasts with the zero-velocity one.

    .venv/bin/python bench/bench_forecast.py [--minutes 1.4] [--out /tmp/bench_forecast] [--clips GLOB]

Each model trains in its own job directory (core.kinematic.train, one torch thread);
evaluation is forecast-eval's (core.kinematic.evaluate.compare) on the held-out clips.
"""
import argparse
import os
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import torch  # noqa: E402

from core.config_util import from_dict  # noqa: E402
from core.jobs import Budget  # noqa: E402
from core.kinematic.dataset import expand_clips, load_clips  # noqa: E402
from core.kinematic.evaluate import compare, format_table  # noqa: E402
from core.kinematic.models import KinematicJobConfig, load_forecaster  # noqa: E402
from core.kinematic.train import train_kinematic  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=1.4, help="training budget per model")
    ap.add_argument("--out", default="/tmp/bench_forecast")
    ap.add_argument("--clips", default=str(ROOT.parent / "shared/mocap/bandai/dataset-2_normal/*.bvh"))
    ap.add_argument("--models", default="cvae,erd,aclstm")
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.monotonic()
    paths = expand_clips([args.clips])
    data = load_clips(paths)
    print(f"loaded {len(paths)} clips in {time.monotonic() - t0:.1f} s", flush=True)
    models = []
    for name in args.models.split(","):
        job_dir = pathlib.Path(args.out) / name
        for f in ("checkpoint.pt", "progress.jsonl"):
            if (job_dir / f).exists():
                os.unlink(job_dir / f)
        job = from_dict(KinematicJobConfig, {"model": name, "data": {"clips": list(paths)}})
        r = train_kinematic(job, Budget(minutes=args.minutes), job_dir, data=data)
        print(f"{name}: {r.iteration} iterations, {r.windows} windows, {r.elapsed_s:.0f} s", flush=True)
        models.append((job_dir, load_forecaster(job_dir)))
    test = set(models[0][1].meta["test_clips"])
    held = load_clips([p for p in paths if os.path.basename(p) in test], signature=data.signature)
    t1 = time.monotonic()
    rows, info = compare(models, held, samples=10, stride=10)
    print(f"evaluated in {time.monotonic() - t1:.1f} s\n")
    print(format_table(rows, info))
    print(f"\ntotal {time.monotonic() - t0:.0f} s")


if __name__ == "__main__":
    main()
