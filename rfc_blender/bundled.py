"""The motion synthesizers that ship with the add-on: `models/<name>/` beside rfc_blender/.

A bundled synthesizer is a synthesizer folder like a trained one (kinematic/ and control/,
see synth_jobs) plus the clips it learned from packed in clips.npz (core.mocap.clipset:
their qpos and the first clip's skeleton; no mocap files ship), so Bake
Synthesis and Bake Crowd work on it right after install, with no training. Its folder is
part of the installed extension and is only read: the synthesis results go to
`<jobs folder>/bundled/<name>/synth/` instead (`results_dir`). When the scene has no
armature of its skeleton, `ensure_rig` imports one: the skeleton of its first clip, in the
rest pose, with the humanoid's mannequin.
"""
import os

import bpy

from . import jobs, mannequin, prefs
from .armature_build import build_armature
from .engine import mocap

MODELS_DIR = os.path.join(jobs.ENGINE_ROOT, "models")
CLIPSET_FILE = mocap.clipset.FILE_NAME
"""The synthesizer's clips, packed (core.mocap.clipset)."""
RIG_PROP = "rfc_bundled_rig"
"""Custom property of an imported bundled rig: the synthesizer's name."""


def is_synthesizer(folder):
    return all(os.path.exists(os.path.join(folder, *p)) for p in
               (("control", "policy.pt"), ("control", "config.json"), ("kinematic", "model.pt")))


def synthesizers(root=MODELS_DIR):
    """{name: folder} of the bundled synthesizers, sorted by name."""
    if not os.path.isdir(root):
        return {}
    return {n: os.path.join(root, n) for n in sorted(os.listdir(root)) if is_synthesizer(os.path.join(root, n))}


def is_bundled(job_dir):
    """job_dir lies in the add-on's models/ folder."""
    try:
        return os.path.commonpath([os.path.abspath(job_dir), MODELS_DIR]) == MODELS_DIR
    except ValueError:  # another drive (Windows)
        return False


def results_dir(context, job_dir):
    """Where synthesis results of job_dir go: its synth/ folder, or for a bundled synthesizer
    (read-only, inside the extension) <jobs folder>/bundled/<name>/synth."""
    if not is_bundled(job_dir):
        return None  # synth_jobs' default, job_dir/synth
    return os.path.join(prefs.jobs_root(context), "bundled", os.path.basename(os.path.normpath(job_dir)), "synth")


def rig_clip(job_dir):
    """The clip whose skeleton the synthesizer's bodies are named after (a core Clip): the
    source clip of its clips.npz, its first clip, from which its humanoid is built.
    MocapFormatError naming the file when it is damaged."""
    path = os.path.join(job_dir, CLIPSET_FILE)
    if not os.path.exists(path):
        raise RuntimeError(f"{job_dir}: no {CLIPSET_FILE} to take the rig from (python -m core pack-clips)")
    return mocap.load_clipset(path).clip


def is_rig(obj, name):
    """obj is the rig imported for bundled synthesizer `name`: its copies (crowd characters,
    Bake Synthesis' new armatures) carry the property too, but also an action."""
    return (obj.type == "ARMATURE" and obj.get(RIG_PROP) == name
            and not (obj.animation_data and obj.animation_data.action))


def find_rig(job_dir):
    """An armature of the scene imported for this bundled synthesizer, if any."""
    name = os.path.basename(os.path.normpath(job_dir))
    return next((obj for obj in bpy.context.scene.objects if is_rig(obj, name)), None)


def import_rig(context, job_dir, python=None):
    """A new armature of the synthesizer's skeleton (its first clip's, rest pose, no action)
    with the humanoid's mannequin; returns the object (active and selected)."""
    clip = rig_clip(job_dir)
    name = os.path.basename(os.path.normpath(job_dir))
    obj = build_armature(context, clip, name=f"{name}_rig", set_scene=False)
    action = obj.animation_data.action if obj.animation_data else None
    obj.animation_data_clear()
    if action is not None and action.users == 0:
        bpy.data.actions.remove(action)
    for bone in obj.pose.bones:  # the rest pose (the clip's first frame stays out of the rig)
        bone.location, bone.scale = (0, 0, 0), (1, 1, 1)
        bone.rotation_quaternion, bone.rotation_euler = (1, 0, 0, 0), (0, 0, 0)
    obj[RIG_PROP] = name
    mannequin.build_mannequin(context, obj, mannequin.humanoid_geoms(clip, python or prefs.interpreter(context)[0]))
    return obj


def ensure_rig(context, job_dir, obj=None, python=None):
    """The armature to bake a bundled synthesizer onto: obj when it has the synthesizer's
    skeleton, else one imported before, else a newly imported rig. (obj, imported: bool)."""
    wanted = {j.name for j in rig_clip(job_dir).skeleton.joints}
    if obj is not None and obj.type == "ARMATURE" and wanted <= set(obj.data.bones.keys()):
        return obj, False
    found = find_rig(job_dir)
    if found is not None:
        return found, False
    return import_rig(context, job_dir, python), True
