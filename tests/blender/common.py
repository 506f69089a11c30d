"""Helpers for the bpy test scripts (each runs in its own process, see runner.py).

A script prints one line `RFC_RESULT {json}` with its measurements and exits 0; any
failed check raises, so the process exits non-zero with a traceback on stderr.
"""
import json
import os
import pathlib
import sys
import traceback

ROOT = pathlib.Path(__file__).resolve().parents[2]
RESULT_TAG = "RFC_RESULT "
TRAIN_PYTHON = os.environ.get("RFC_TRAIN_PYTHON") or sys.executable
"""The training interpreter the scripts give the add-on: RFC_TRAIN_PYTHON, else this one.

Blender 5.1+ (bpy 5.1-5.3) runs Python 3.13, where the engine's torch is not installed in
the bpy venv (PyPI's Linux torch is the CUDA build): the engine then runs in another Python,
as it does for an animator whose training environment is not Blender's.
"""


def use_source_tree():
    """Register the add-on from the source tree (rfc_blender and core as top-level packages)."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    import rfc_blender

    rfc_blender.register()
    return rfc_blender


def run(main):
    """Run `main(*sys.argv[1:])` and end the process (see `anim_compat.exit_process`).

    The bpy 4.2/4.5 module builds crash or hang at exit once the add-on registered its
    settings; this ends the process with status 0, or 1 after printing the traceback.
    """
    try:
        main(*sys.argv[1:])
        status = 0
    except Exception:
        traceback.print_exc()
        status = 1
    if "bpy" not in sys.modules:
        sys.exit(status)
    if str(ROOT) not in sys.path:  # check_install.py keeps the source tree off sys.path
        sys.path.append(str(ROOT))
    from rfc_blender import anim_compat

    anim_compat.exit_process(status)


def result(**values):
    """Report the script's measurements to the test (one JSON line on stdout)."""
    print(RESULT_TAG + json.dumps(values), flush=True)


class StubLayout:
    """Stands in for a UILayout in background mode (panels never draw there): records
    (method, text) of every call, e.g. ('label', 'MPJPE 85 mm world')."""

    def __init__(self, calls):
        self.calls = calls

    def __getattr__(self, name):
        def call(*args, **kwargs):
            self.calls.append((name, kwargs.get("text", "")))
            return StubLayout(self.calls)
        return call

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)


def scene_counts():
    """How many objects, armatures and actions the file holds (to check nothing was added)."""
    import bpy

    return {"objects": len(bpy.data.objects), "armatures": len(bpy.data.armatures), "actions": len(bpy.data.actions)}


def bone_heads(obj, names, frames):
    """World heads (len(frames), len(names), 3) of the evaluated pose bones at scene frames."""
    import bpy
    import numpy as np

    scene = bpy.context.scene
    order = [obj.pose.bones.find(n) for n in names]
    assert min(order) >= 0, "a joint has no bone"
    n_bones = len(obj.pose.bones)
    buf = np.empty(16 * n_bones, dtype=np.float32)
    out = np.empty((len(frames), len(names), 3))
    for k, f in enumerate(frames):
        scene.frame_set(int(f))
        depsgraph = bpy.context.evaluated_depsgraph_get()
        ob_eval = obj.evaluated_get(depsgraph)
        ob_eval.pose.bones.foreach_get("matrix", buf)
        mats = buf.reshape(n_bones, 4, 4).transpose(0, 2, 1)[order]
        world = np.array(ob_eval.matrix_world)
        out[k] = mats[:, :3, 3] @ world[:3, :3].T + world[:3, 3]
    return out
