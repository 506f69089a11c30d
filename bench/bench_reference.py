"""Clip -> humanoid -> reference time of a 10,000-frame clip, and kinematic replay speed.

The clip is CMU 01_03 (BVH, 120 fps) with its data rows looped to 10,000 frames in a
temporary file (bench_parse.looped_cmu), or the project's synthetic walk without the shared
data. Timed separately (best of --repeats): load() (parse, units, up axis), build() (the
MuJoCo humanoid, including fitting its joint ranges to the whole clip), make_reference()
(resample to 30 Hz, qpos, per-frame kinematics, velocities). Target (issue 3 / foundation):
parse + reference under 1 s.

Kinematic replay: mj_kinematics over the reference's qpos, frames per second, for the paper
humanoid (CMU 05_06 on subject 08's ASF, 38 DoFs; its 30 Hz reference looped to 10,000
frames) and for the 01_03 humanoid.
Run: .venv/bin/python bench/bench_reference.py [--frames 10000] [--repeats 3]
"""
import argparse
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
sys.path.insert(0, HERE)

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from bench_parse import best_of, looped_cmu  # noqa: E402

from core.cli import default_mocap_dir  # noqa: E402
from core.humanoid import build  # noqa: E402
from core.mocap import load  # noqa: E402
from core.mocap.synthetic import write_walk_bvh  # noqa: E402
from core.reference import make_reference  # noqa: E402


def replay_fps(model, qpos, repeats):
    """Frames per second of mj_kinematics over qpos (F, nq), best of `repeats`."""
    data = mujoco.MjData(model)

    def run():
        for q in qpos:
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)

    t, _ = best_of(run, repeats)
    return len(qpos) / t


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--frames", type=int, default=10_000, help="frames of the looped clip")
    p.add_argument("--repeats", type=int, default=3, help="best of this many runs of each step")
    args = p.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "clip.bvh")
        what = "CMU 01_03 looped"
        if looped_cmu(path, args.frames) is None:
            write_walk_bvh(path, frames=args.frames, fps=120.0)
            what = "synthetic walk"
        size_mb = os.path.getsize(path) / 1e6
        t_load, clip = best_of(lambda: load(path), args.repeats)
    t_build, hum = best_of(lambda: build(clip), args.repeats)
    t_ref, ref = best_of(lambda: make_reference(clip, hum), args.repeats)
    m = hum.model
    print(f"clip: {what}, {clip.frames} frames at {clip.fps:g} fps ({clip.duration_s:.0f} s), "
          f"{len(clip.skeleton.joints)} joints, {size_mb:.1f} MB; humanoid preset {hum.preset!r}: nq {m.nq}, "
          f"nbody {m.nbody}; reference {ref.frames} frames at {ref.fps:g} Hz")
    print(f"best of {args.repeats}; load average {os.getloadavg()[0]:.2f} (2 shared cores: figures move with the load)")
    print(f"load()            {t_load * 1e3:8.1f} ms   {clip.frames / t_load:9.0f} clip frames/s")
    print(f"build()           {t_build * 1e3:8.1f} ms")
    print(f"make_reference()  {t_ref * 1e3:8.1f} ms   {ref.frames / t_ref:9.0f} reference frames/s")
    total = t_load + t_build + t_ref
    print(f"load + reference  {(t_load + t_ref) * 1e3:8.1f} ms   (target < 1000 ms: "
          f"{'met' if t_load + t_ref < 1.0 else 'NOT met'})")
    print(f"total (all three) {total * 1e3:8.1f} ms   ({'under' if total < 1.0 else 'over'} 1 s)")

    print("kinematic replay (mj_kinematics per frame, one MjData):")
    root = default_mocap_dir()
    amc = os.path.join(root, "cmu", "amc", "05_06.amc") if root else None
    if amc and os.path.isfile(amc):
        paper_clip = load(amc, asf=os.path.join(root, "cmu", "asf", "08.asf"))
        paper = build(paper_clip)
        paper_ref = make_reference(paper_clip, paper)
        qpos = paper_ref.qpos[np.arange(args.frames) % paper_ref.frames]
        pm = paper.model
        print(f"  paper humanoid (05_06 on 08.asf, nq {pm.nq}, {pm.nv} DoFs, nbody {pm.nbody}), {len(qpos)} frames: "
              f"{replay_fps(pm, qpos, args.repeats):9.0f} frames/s")
    else:
        print("  paper humanoid: skipped (no ../shared/mocap/cmu/amc/05_06.amc)")
    print(f"  {what} humanoid (nq {m.nq}), {ref.frames} frames: {replay_fps(m, ref.qpos, args.repeats):9.0f} frames/s")


if __name__ == "__main__":
    main()
