"""`python -m core demo`: what exists of the pipeline, end to end (for now: a clip in).

Loads the paper's ballet clip (CMU 05_06 on subject 08's skeleton) from ../shared/mocap,
or, when that is absent, a synthetic walk that it writes to a temporary directory, and
prints its summary and its 30 Hz resampling. Later stages (humanoid, reference, training)
will add their steps here.
"""
import os
import tempfile

from ..cli import default_mocap_dir
from ..mocap import load
from ..mocap.synthetic import write_walk_bvh
from .inspect import describe, format_text

POLICY_HZ = 30


def add_parser(subparsers):
    p = subparsers.add_parser("demo", help="run what exists of the pipeline on a real (or synthetic) clip")
    p.add_argument("--synthetic", action="store_true", help="use the synthetic walk even when ../shared/mocap exists")


def demo_clip(synthetic=False, tmpdir=None):
    """(clip, description): 05_06.amc on 08.asf when available, else the synthetic walk in tmpdir."""
    root = None if synthetic else default_mocap_dir()
    if root:
        amc, asf = os.path.join(root, "cmu", "amc", "05_06.amc"), os.path.join(root, "cmu", "asf", "08.asf")
        if os.path.isfile(amc) and os.path.isfile(asf):
            return load(amc, asf=asf), "CMU 05_06 (ballet) on subject 08's skeleton, as in the RFC paper"
    path = write_walk_bvh(os.path.join(tmpdir or tempfile.mkdtemp(), "synthetic_walk.bvh"), frames=240)
    return load(path), "synthetic walk (../shared/mocap not found)"


def run(args):
    with tempfile.TemporaryDirectory() as tmp:
        clip, what = demo_clip(args.synthetic, tmp)
        print(f"clip: {what}")
        print(format_text(describe(clip)))
        low = clip.resample(POLICY_HZ)
        print(f"\nresampled to {POLICY_HZ} Hz for the policy: {low.frames} frames, {low.duration_s:.3f} s")
    return 0
