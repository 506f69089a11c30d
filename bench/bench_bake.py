"""Bake speed: 30 bones x 3,000 frames of a synthetic result onto an armature (bpy module).

Prints the time of the whole `bake_pose` (pose math + 210 F-Curves keyed with
keyframe_points.add + foreach_set) and of one residual-force arrow, and the per-key rate.
Target: well under a second. Run: .venv/bin/python bench/bench_bake.py
"""
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rfc_bench_"))
sys.path.insert(0, str(ROOT))

BONES, FRAMES = 30, 3000


def main():
    import bpy

    from core.rotations import matrix_to_quat, axis_angle_matrix
    from rfc_blender import bake

    arm = bpy.data.armatures.new("Bench")
    obj = bpy.data.objects.new("Bench", arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    prev = None
    for i in range(BONES):
        eb = arm.edit_bones.new(f"b{i}")
        eb.head, eb.tail = (0.0, 0.0, 0.1 * i), (0.0, 0.02, 0.1 * i + 0.1)
        eb.parent = prev
        prev = eb
    bpy.ops.object.mode_set(mode="OBJECT")
    rng = np.random.default_rng(0)
    t = np.arange(FRAMES) / 30.0
    quat = np.empty((FRAMES, BONES, 4))
    for b in range(BONES):
        axis = rng.normal(size=3)
        quat[:, b] = matrix_to_quat(np.stack([axis_angle_matrix(axis / np.linalg.norm(axis), a)
                                              for a in 0.5 * np.sin(t + b)]))
    result = {"body_names": [f"b{i}" for i in range(BONES)], "body_quat": quat,
              "body_pos": rng.normal(size=(FRAMES, BONES, 3)), "fps": np.array(30.0),
              "residual_force": rng.normal(scale=50.0, size=(FRAMES, 1, 3)),
              "residual_point": rng.normal(size=(FRAMES, 1, 3)), "residual_mode": np.array("implicit")}
    frames = 1.0 + np.arange(FRAMES)
    t0 = time.perf_counter()
    bake.bake_pose(obj, result, frames, "BenchAction")
    t_pose = time.perf_counter() - t0
    t0 = time.perf_counter()
    bake.bake_arrows(bpy.context, result, frames, "bench")
    t_arrow = time.perf_counter() - t0
    keys = BONES * 7 * FRAMES
    print(f"bake {BONES} bones x {FRAMES} frames: {t_pose:.3f} s ({keys:,} keys, {keys / t_pose / 1e6:.1f} M keys/s); "
          f"one force arrow x {FRAMES} frames: {t_arrow:.3f} s; target < 1 s: {'ok' if t_pose < 1.0 else 'SLOW'}")


if __name__ == "__main__":
    main()
