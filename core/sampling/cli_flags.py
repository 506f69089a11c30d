"""The sampler flags shared by `train` and `train-dual` (the job config's `sampler` section)."""
from .config import BACKENDS


def add_sampling_flags(p):
    p.add_argument("--backend", choices=BACKENDS,
                   help="where the environments run: local (in this process), processes (one per worker), ray "
                        "(default: processes with one worker per thread when --threads is 2 or more, else local)")
    p.add_argument("--workers", type=int, help="sampling workers the environments are split over "
                        "(default 1; without --backend and with --threads N of 2 or more: N)")
    p.add_argument("--ray-address", help="Ray cluster to join: auto, HOST:6379 or ray://HOST:10001 "
                                         "(default: RAY_ADDRESS, else a private Ray instance)")


def apply_sampling_flags(raw, args):
    """raw config dict with the flags given on top of its `sampler` section."""
    sampler = dict(raw.get("sampler") or {})
    for key, value in (("backend", args.backend), ("workers", args.workers), ("address", args.ray_address)):
        if value is not None:
            sampler[key] = value
    if sampler:
        raw["sampler"] = sampler
    return raw
