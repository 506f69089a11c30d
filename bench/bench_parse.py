"""Parse + resample time of a 10,000-frame BVH clip (printed, not asserted).

The clip is CMU 01_03 (31 joints, 96 channels) looped to 10,000 frames in a temporary file
when ../shared/mocap is there, else the project's synthetic walk (18 joints, 57 channels).
Run: .venv/bin/python bench/bench_parse.py
"""
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from core.cli import default_mocap_dir  # noqa: E402
from core.mocap import load  # noqa: E402
from core.mocap.bvh import parse_bvh  # noqa: E402
from core.mocap.synthetic import write_walk_bvh  # noqa: E402

FRAMES = 10_000
REPEATS = 3


def looped_cmu(path, frames):
    """01_03.bvh with its data rows repeated to `frames` rows; None without the shared data."""
    root = default_mocap_dir()
    src = os.path.join(root, "cmu", "bvh", "01_03.bvh") if root else None
    if not src or not os.path.isfile(src):
        return None
    lines = open(src).read().splitlines()
    start = next(i for i, s in enumerate(lines) if s.strip().lower().startswith("frame time")) + 1
    head, rows = lines[:start], [s for s in lines[start:] if s.strip()]
    head = [f"Frames: {frames}" if s.strip().lower().startswith("frames:") else s for s in head]
    with open(path, "w") as f:
        f.write("\n".join(head + [rows[k % len(rows)] for k in range(frames)]) + "\n")
    return path


def best_of(fn, repeats=REPEATS):
    """(best wall time in seconds, last result)."""
    best, out = float("inf"), None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main():
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "clip.bvh")
        what = "CMU 01_03 looped"
        if looped_cmu(path, FRAMES) is None:
            write_walk_bvh(path, frames=FRAMES, fps=120.0)
            what = "synthetic walk"
        size_mb = os.path.getsize(path) / 1e6
        t_parse, _ = best_of(lambda: parse_bvh(path))
        t_load, clip = best_of(lambda: load(path))
        t_resample, low = best_of(lambda: clip.resample(30))
        t_fk, _ = best_of(lambda: clip.joint_positions())
    n = clip.frames
    print(f"clip: {what}, {n} frames at {clip.fps:g} fps, {len(clip.skeleton.joints)} joints, "
          f"{clip.skeleton.ndof} rotation DoFs, {size_mb:.1f} MB")
    print(f"parse (text -> arrays)            {t_parse * 1e3:8.1f} ms   {n / t_parse:10.0f} frames/s")
    print(f"load (parse + units/up detection) {t_load * 1e3:8.1f} ms   {n / t_load:10.0f} frames/s")
    print(f"resample 120 -> 30 Hz             {t_resample * 1e3:8.1f} ms   ({low.frames} frames)")
    print(f"load + resample                   {(t_load + t_resample) * 1e3:8.1f} ms")
    print(f"forward kinematics, all frames    {t_fk * 1e3:8.1f} ms   {n / t_fk:10.0f} frames/s")


if __name__ == "__main__":
    main()
