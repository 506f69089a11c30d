"""Round trips through rfc_blender.export: armature + action + frame range -> core Clip.

usage: python check_export.py BVH AMC ASF
  1. BVH imported with the add-on's operator -> export -> joint positions match core's load.
  2. AMC likewise, exporting a sub-range through an explicitly given action.
  3. BVH imported with Blender's own importer (Euler bones, its own rolls) -> export -> match.
  4. A hand-keyed armature (Euler keys via keyframe_insert, a rolled bone, a moving and scaled
     object) -> export -> match Blender's own evaluated world bone heads.
"""
import sys
import time

import numpy as np

import common


def max_err_mm(exported, reference, ref_frames):
    """Largest joint distance (mm) between two clips, joints matched by name."""
    names = [j.name for j in exported.skeleton.joints]
    ref_names = [j.name for j in reference.skeleton.joints]
    assert sorted(names) == sorted(ref_names), (names, ref_names)
    order = [ref_names.index(n) for n in names]
    a = exported.joint_positions()
    b = reference.joint_positions()[ref_frames][:, order]
    return float(np.linalg.norm(a - b, axis=-1).max() * 1000)


def main(bvh, amc, asf):
    import bpy

    common.use_source_tree()
    from core.mocap import load
    from rfc_blender import export

    out = {}
    scene = bpy.context.scene

    bpy.ops.rfc.import_bvh(filepath=bvh, mannequin=False)
    obj = bpy.context.object
    ref = load(bvh)
    t0 = time.perf_counter()
    clip = export.armature_to_clip(obj, frame_start=1, frame_end=120)
    out["export_s_per_frame"] = (time.perf_counter() - t0) / 120
    out["bvh_frames"] = clip.frames
    out["bvh_fps"] = clip.fps
    out["bvh_err_mm"] = max_err_mm(clip, ref, np.arange(120))
    out["bvh_translating"] = [j.name for j in clip.skeleton.joints if j.has_translation]
    out["bvh_dofs"] = clip.skeleton.ndof

    bpy.ops.rfc.import_amc(filepath=amc, asf=asf, mannequin=False)
    amc_obj = bpy.context.object
    amc_action = amc_obj.animation_data.action
    amc_obj.animation_data.action = None  # export must play the action it is given
    ref = load(amc, asf=asf)
    clip = export.armature_to_clip(amc_obj, action=amc_action, frame_start=101, frame_end=160)
    out["amc_frames"] = clip.frames
    out["amc_err_mm"] = max_err_mm(clip, ref, np.arange(100, 160))
    out["amc_action_restored"] = amc_obj.animation_data.action is None

    ref = load(bvh)
    bpy.ops.import_anim.bvh(filepath=bvh, global_scale=ref.scale, rotate_mode="NATIVE")
    native = bpy.context.object
    assert native.type == "ARMATURE" and native != obj
    start = int(native.animation_data.action.frame_range[0])
    clip = export.armature_to_clip(native, frame_start=start, frame_end=start + 59)
    out["native_rotation_mode"] = native.pose.bones[0].rotation_mode
    out["native_err_mm"] = max_err_mm(clip, ref, np.arange(60))
    out["frame_current"] = scene.frame_current  # export restores the current frame
    out["hand_err_mm"], out["hand_translating"] = hand_keyed(scene)
    common.result(**out)


def hand_keyed(scene):
    """Max error (mm) of exporting a small hand-keyed rig, and its translating joints."""
    import bpy
    from rfc_blender import export

    arm = bpy.data.armatures.new("Hand")
    obj = bpy.data.objects.new("Hand", arm)
    scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    spec = [("hip", None, (0, 0, 1), (0, 0, 1.3), 0.0), ("thigh", "hip", (0.1, 0, 1), (0.1, 0.05, 0.5), 0.7),
            ("shin", "thigh", (0.1, 0.05, 0.5), (0.12, 0.0, 0.1), -0.3), ("tail", "hip", (0, -0.1, 1), (0, -0.5, 1.2), 0.0)]
    for name, parent, head, tail, roll in spec:
        eb = arm.edit_bones.new(name)
        eb.head, eb.tail, eb.roll = head, tail, roll
        if parent:
            eb.parent = arm.edit_bones[parent]
            eb.use_connect = name == "shin"
    bpy.ops.object.mode_set(mode="OBJECT")
    obj.scale = (0.5, 0.5, 0.5)
    for frame in (1, 10, 20):
        obj.location = (0.01 * frame, 0.0, 0.02 * frame)
        obj.rotation_euler = (0.0, 0.0, 0.03 * frame)
        obj.keyframe_insert("location", frame=frame)
        obj.keyframe_insert("rotation_euler", frame=frame)
        for k, pb in enumerate(obj.pose.bones):
            pb.rotation_mode = "XYZ" if k % 2 else "ZXY"
            pb.rotation_euler = (0.05 * frame, -0.03 * frame * k, 0.02 * frame)
            pb.keyframe_insert("rotation_euler", frame=frame)
        obj.pose.bones["hip"].location = (0.0, 0.01 * frame, 0.0)
        obj.pose.bones["hip"].keyframe_insert("location", frame=frame)
    clip = export.armature_to_clip(obj, frame_start=1, frame_end=20)
    names = [j.name for j in clip.skeleton.joints]
    heads = common.bone_heads(obj, names, range(1, 21))
    # the clip is in world space (the object's motion folded into the root): compare directly
    err = np.linalg.norm(heads - clip.joint_positions(), axis=-1).max() * 1000
    return float(err), [j.name for j in clip.skeleton.joints if j.has_translation]


if __name__ == "__main__":
    common.run(main)
