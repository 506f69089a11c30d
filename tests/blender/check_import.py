"""Import a clip with the add-on's operator and compare evaluated bone heads with core.

usage: python check_import.py FILE [ASF] [MAX_FRAMES]
"""
import sys

import numpy as np

import common


def main(path, asf="", max_frames=300):
    import bpy

    rfc_blender = common.use_source_tree()
    from core.mocap import load

    before = common.scene_counts()
    if path.lower().endswith(".amc"):
        ret = bpy.ops.rfc.import_amc(filepath=path, asf=asf, mannequin=False)
    else:
        ret = bpy.ops.rfc.import_bvh(filepath=path, mannequin=False)
    assert ret == {"FINISHED"}, ret
    after = common.scene_counts()
    obj = bpy.context.object
    assert obj.type == "ARMATURE"
    clip = load(path, asf=asf or None)
    names = [j.name for j in clip.skeleton.joints]
    scene = bpy.context.scene
    n = min(int(max_frames), clip.frames)
    step = max(1, clip.frames // n)
    idx = np.arange(0, clip.frames, step)[:n]
    heads = common.bone_heads(obj, names, scene.frame_start + idx)
    err = np.linalg.norm(heads - clip.joint_positions()[idx], axis=-1)
    from rfc_blender import anim_compat

    fcurves = anim_compat.object_fcurves(obj)
    common.result(
        max_err_mm=float(err.max() * 1000), frames_checked=int(len(idx)), bones=len(obj.data.bones),
        joints=len(names), fps=scene.render.fps / scene.render.fps_base, clip_fps=clip.fps,
        frame_start=scene.frame_start, frame_end=scene.frame_end, clip_frames=clip.frames,
        fcurves=len(fcurves), keys=sorted({len(fc.keyframe_points) for fc in fcurves}),
        added={k: after[k] - before[k] for k in after}, action=obj.animation_data.action.name,
        undo={op.bl_idname: "UNDO" in op.bl_options for op in (bpy.types.RFC_OT_import_bvh, bpy.types.RFC_OT_import_amc)},
        file_import_menu=rfc_blender.ui.menus.draw_import in bpy.types.TOPBAR_MT_file_import.draw._draw_funcs,
        sidebar_panel=bpy.types.VIEW3D_PT_rfc_import.bl_category)


if __name__ == "__main__":
    common.run(main)
