"""Armature + action + frame range -> a core Clip: the general path into training.

Any armature works, whatever made its motion (the RFC importers, Blender's own BVH
importer, hand keys, constraints, NLA): the pose is evaluated by Blender frame by frame
and read back as bone matrices, so what the user sees is what gets trained on. The math
(rest pose -> skeleton, pose -> per-joint XYZ hinge angles and root translation) is
`rig_math.clip_from_pose`.
"""
import bpy
import numpy as np

from . import anim_compat, rig_math


def bone_order(armature):
    """Bones of an armature data-block with every parent before its children."""
    ordered, seen = [], set()

    def visit(bone):
        if bone.name in seen:
            return
        if bone.parent is not None:
            visit(bone.parent)
        seen.add(bone.name)
        ordered.append(bone)

    for bone in armature.bones:
        visit(bone)
    return ordered


def action_frame_range(action):
    """Whole frames (start, end) covered by an action's keys."""
    start, end = action.frame_range
    return int(np.floor(start + 1e-6)), int(np.ceil(end - 1e-6))


def armature_to_clip(obj, action=None, frame_start=None, frame_end=None, scene=None):
    """Evaluate armature object `obj` over a frame range and return it as a core Clip.

    action: played for the export (the object's own is restored afterwards); default the
    object's current action. frame_start/frame_end (inclusive) default to the action's key
    range, else the scene's range. The frame rate is the scene's (fps / fps_base).
    """
    if obj is None or obj.type != "ARMATURE":
        raise ValueError("export needs an armature object")
    scene = scene or bpy.context.scene
    previous = anim_compat.assign_action(obj, action) if action is not None else None
    current_frame = scene.frame_current
    try:
        playing = obj.animation_data.action if obj.animation_data else None
        if frame_start is None or frame_end is None:
            start, end = action_frame_range(playing) if playing else (scene.frame_start, scene.frame_end)
            frame_start = start if frame_start is None else frame_start
            frame_end = end if frame_end is None else frame_end
        if frame_end < frame_start:
            raise ValueError(f"empty frame range {frame_start}-{frame_end}")
        bones = bone_order(obj.data)
        names = [b.name for b in bones]
        index = {b.name: i for i, b in enumerate(bones)}
        parents = [index[b.parent.name] if b.parent else -1 for b in bones]
        rest = np.array([np.array(b.matrix_local) for b in bones])
        tails = np.array([np.array(b.tail_local) for b in bones])
        posed, matrix_world = _evaluate(obj, scene, [obj.pose.bones.find(n) for n in names],
                                        range(int(frame_start), int(frame_end) + 1))
        _check_finite(obj, posed, names, int(frame_start))
    finally:
        scene.frame_set(current_frame)
        if previous is not None:
            anim_compat.assign_action(obj, *previous)
    fps = scene.render.fps / scene.render.fps_base
    source = obj.get("rfc_source", "") or f"blender:{obj.name}"
    return rig_math.clip_from_pose(names, parents, rest, posed, fps, matrix_world, tails, source)


def _check_finite(obj, posed, names, frame_start):
    """ValueError naming the bone, the frame and the F-curve when a key (a broken F-curve, a
    script's NaN) made a pose matrix NaN or infinite: it would reach the simulator as NaN."""
    bad = ~np.isfinite(posed).all(axis=(2, 3))  # (F, J)
    if not bad.any():
        return
    k, j = map(int, np.argwhere(bad)[0])
    curves = [f"{fc.data_path}[{fc.array_index}]" for fc in anim_compat.object_fcurves(obj)
              if f'"{names[j]}"' in fc.data_path and any(not np.isfinite(v) for kp in fc.keyframe_points for v in kp.co)]
    where = f"; its F-curve {', '.join(curves)} has a NaN or infinite key" if curves else ""
    raise ValueError(f"'{obj.name}': bone '{names[j]}' is NaN or infinite at frame {frame_start + k} "
                     f"({int(bad.sum())} bone-frames in all){where}: fix or delete those keys")


def _evaluate(obj, scene, order, frames):
    """Pose-bone matrices (F, J, 4, 4) at each frame and the object's matrix at the first.

    An animated object transform is folded into the pose: the matrices are in the space
    of the first frame's object transform, which is returned with them.
    """
    n_bones = len(obj.pose.bones)
    buf = np.empty(16 * n_bones, dtype=np.float32)
    out = np.empty((len(frames), len(order), 4, 4))
    first_world = first_inv = None
    for k, frame in enumerate(frames):
        scene.frame_set(frame)
        ob_eval = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        ob_eval.pose.bones.foreach_get("matrix", buf)  # column-major 4x4 per bone
        mats = buf.reshape(n_bones, 4, 4).transpose(0, 2, 1)[order]
        world = np.array(ob_eval.matrix_world)
        if first_world is None:
            first_world, first_inv = world, np.linalg.inv(world)
        out[k] = mats if np.allclose(world, first_world) else first_inv @ world @ mats
    return out, first_world
