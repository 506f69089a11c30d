"""The warm-start flags shared by `train` and `train-dual` (core.jobs.run: init_from, init_policy)."""
from .run import WARM_POLICIES


def add_warm_start_flags(p):
    p.add_argument("--init-from", metavar="JOB_DIR",
                   help="warm start a new job from another job's networks (same observation and action sizes)")
    p.add_argument("--init-policy", choices=WARM_POLICIES, default="last",
                   help="with --init-from: its last checkpoint's policy (default), or its best.pt (what it plays)")
