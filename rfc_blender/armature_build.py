"""core Clip -> a new armature object with one bone per joint and an action that plays the clip.

The armature object sits at the world origin with identity transform, so its evaluated bone
heads are the clip's joint positions (metres, z up); the math is in `rig_math`.
"""
import os

import bpy
import numpy as np

from . import anim_compat, rig_math
from .engine import mocap

SOURCE_PROP = "rfc_source"
"""Custom property on the armature object: the file it was imported from."""
FPS_PROP = "rfc_fps"
"""Custom property on the armature object: clip frames per second (one key per clip frame)."""
IMPORT_PROP = "rfc_import"
"""Custom property on the armature object: JSON of how the file was read (asf, up_axis, units,
fps, frame_start, action), so training can use the original file."""


def _unique_bone_names(joints):
    """Bone names (<= 63 bytes, unique) for the joints, in joint order."""
    names, seen = [], set()
    for j in joints:
        base = j.name.encode("utf-8")[:63].decode("utf-8", "ignore") or "joint"
        name, k = base, 1
        while name in seen:
            suffix = f".{k:03d}"
            name = base.encode("utf-8")[: 63 - len(suffix)].decode("utf-8", "ignore") + suffix
            k += 1
        seen.add(name)
        names.append(name)
    return names


def _build_bones(context, obj, clip, names):
    """Create the edit bones (rest pose) of `obj`; returns rest rotations (J,3,3) and heads (J,3)."""
    heads, tails = rig_math.bone_layout(clip.skeleton)
    view_layer = context.view_layer
    previous_active = view_layer.objects.active
    view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        edit_bones = obj.data.edit_bones
        created = []
        for i, j in enumerate(clip.skeleton.joints):
            eb = edit_bones.new(names[i])
            eb.head = heads[i]
            eb.tail = tails[i]
            eb.roll = 0.0
            eb.use_connect = False
            if j.parent >= 0:
                eb.parent = created[j.parent]
            created.append(eb)
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
        view_layer.objects.active = previous_active
    bones = obj.data.bones
    rest = np.array([np.array(bones[n].matrix_local) for n in names])
    return rest[:, :3, :3], rest[:, :3, 3]


def _write_action(obj, clip, names, rest_rot, rest_heads, frame_start):
    """Key every pose bone's quaternion (and location where the joint translates)."""
    quats, locs = rig_math.pose_basis(clip, rest_rot, rest_heads)
    action, fcurves = anim_compat.new_action(obj, f"{obj.name}Action")
    frames = frame_start + np.arange(clip.frames, dtype=float)
    for i, j in enumerate(clip.skeleton.joints):
        pbone = obj.pose.bones[names[i]]
        pbone.rotation_mode = "QUATERNION"
        path = f'pose.bones["{bpy.utils.escape_identifier(names[i])}"]'
        for k in range(4):
            fc = anim_compat.new_fcurve(fcurves, f"{path}.rotation_quaternion", k, names[i])
            anim_compat.write_keys(fc, frames, quats[:, i, k])
        if j.has_translation:
            for k in range(3):
                fc = anim_compat.new_fcurve(fcurves, f"{path}.location", k, names[i])
                anim_compat.write_keys(fc, frames, locs[:, i, k])
    return action


def set_scene_timing(scene, fps, frame_start, frames):
    """Scene frame rate (fps + fps_base, e.g. 24/1.001 for 23.976) and range for a clip."""
    scene.render.fps, scene.render.fps_base = rig_math.blender_fps(fps)
    scene.frame_start = frame_start
    scene.frame_end = frame_start + frames - 1
    scene.frame_set(frame_start)


def build_armature(context, clip, name=None, frame_start=1, set_scene=True):
    """Create and link an armature object that plays `clip`; returns the object.

    The object is linked to the active collection, selected and made active. One bone per
    joint, named as in the file; the action keys every frame from `frame_start`. With
    `set_scene`, the scene's fps and frame range follow the clip. On failure nothing new
    is left in the file.
    """
    name = name or os.path.splitext(os.path.basename(clip.source))[0] or "Mocap"
    if context.object is not None and context.object.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    action = None
    try:
        context.collection.objects.link(obj)
        names = _unique_bone_names(clip.skeleton.joints)
        rest_rot, rest_heads = _build_bones(context, obj, clip, names)
        action = _write_action(obj, clip, names, rest_rot, rest_heads, frame_start)
        obj[SOURCE_PROP] = clip.source
        obj[FPS_PROP] = float(clip.fps)
        obj.show_in_front = True
        if set_scene:
            set_scene_timing(context.scene, clip.fps, frame_start, clip.frames)
    except Exception:
        if action is not None:
            bpy.data.actions.remove(action)
        bpy.data.objects.remove(obj)
        bpy.data.armatures.remove(arm)
        raise
    for other in context.view_layer.objects.selected:
        other.select_set(False)
    obj.select_set(True)
    context.view_layer.objects.active = obj
    return obj


def import_mocap(context, filepath, asf=None, up_axis="auto", units="auto", fps=None,
                 frame_start=1, set_scene=True, scale=1.0, target_height=0.0):
    """Read a .bvh or .amc (+ .asf) with core and build its armature; returns (object, clip).

    scale / target_height (metres, 0: off): as core.mocap.load. Raises MocapFormatError
    (file, line, problem) before anything is created.
    """
    clip = mocap.load(filepath, asf=asf or None, up_axis=up_axis, units=units, fps=fps, scale=scale,
                      target_height=target_height or None)
    return build_armature(context, clip, frame_start=frame_start, set_scene=set_scene), clip
