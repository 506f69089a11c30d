"""Bake Physics: a tiny trained job -> evaluate (result.npz missing) -> a new action whose
evaluated bones match result.npz, and keyed force arrows.

usage: python check_bake.py WORKDIR
The armature object is moved, turned and scaled before training, so the bake has to undo
the object transform as well.
"""
import json
import os

import numpy as np

import common

TINY = {"env": {"num_envs": 2, "num_threads": 1},
        "ppo": {"samples_per_iter": 128, "minibatch_size": 64, "epochs": 1, "policy_hidden": [32],
                "value_hidden": [32]}}


def main(workdir):
    import bpy

    common.use_source_tree()
    from core.mocap.synthetic import write_walk_bvh
    from core.rotations import quat_to_matrix
    from rfc_blender import anim_compat, bake, jobs, mannequin, prefs, training
    from rfc_blender.operators.train import RFC_OT_bake

    prefs.FALLBACK.jobs_dir = os.path.join(workdir, "jobs")
    prefs.FALLBACK.python_path = common.TRAIN_PYTHON
    bvh = write_walk_bvh(os.path.join(workdir, "walk.bvh"), frames=60)
    assert bpy.ops.rfc.import_bvh(filepath=bvh) == {"FINISHED"}
    obj = bpy.context.object
    obj.location = (0.5, -1.0, 0.0)
    obj.rotation_euler = (0.0, 0.0, 0.7)
    obj.scale = (1.1, 1.1, 1.1)
    bpy.context.view_layer.update()
    scene = bpy.context.scene
    scene.rfc.armature = obj
    info = training.start(bpy.context, obj, iterations=2, overrides=TINY, mode="implicit")
    jobs.wait(info, timeout_s=180)
    assert info.state == jobs.DONE, (info.state, info.message)
    assert not os.path.exists(os.path.join(info.job_dir, "result.npz"))
    scene.rfc.newtons_per_metre = 100.0
    scene.rfc.bake_target = "COPY"
    before = len(bpy.data.objects)
    ret = bpy.ops.rfc.bake(job_dir=info.job_dir)
    assert ret == {"FINISHED"}, ret
    res = bake.load_result(info.job_dir)
    dest = bpy.data.objects[f"{obj.name}_RFC"]
    out = {"undo": "UNDO" in RFC_OT_bake.bl_options, "objects_added": len(bpy.data.objects) - before,
           "result_frames": int(res["body_pos"].shape[0]), "bodies": len(res["body_names"]),
           "bones": len(dest.pose.bones), "original_action": obj.animation_data.action.name,
           "mannequin_source": len(mannequin.mannequin_of(obj)), "mannequin_copy": len(mannequin.mannequin_of(dest))}
    fcurves = anim_compat.object_fcurves(dest)
    out["fcurves"] = len(fcurves)
    out["keys"] = sorted({len(fc.keyframe_points) for fc in fcurves})
    names = res["body_names"]
    frames = bake.result_frames(res, info.meta, scene)
    out["frames_integral"] = bool(np.allclose(frames, np.round(frames)))
    heads = common.bone_heads(dest, names, np.round(frames).astype(int))
    out["pos_err_mm"] = float(np.linalg.norm(heads - res["body_pos"], axis=-1).max() * 1000)
    # orientations: world bone rotation = R_body @ (world rest rotation)
    w = np.array(dest.matrix_world)
    w_rot = w[:3, :3] / np.linalg.norm(w[:3, :3], axis=0)
    rest = np.array([np.array(dest.data.bones[n].matrix_local)[:3, :3] for n in names])
    n_b = len(dest.pose.bones)
    buf = np.empty(16 * n_b, dtype=np.float32)
    order = [dest.pose.bones.find(n) for n in names]
    err = 0.0
    for k, f in enumerate(np.round(frames).astype(int)):
        scene.frame_set(int(f))
        ev = dest.evaluated_get(bpy.context.evaluated_depsgraph_get())
        ev.pose.bones.foreach_get("matrix", buf)
        mats = buf.reshape(n_b, 4, 4).transpose(0, 2, 1)[order][:, :3, :3]
        got = w_rot @ mats @ np.swapaxes(w_rot @ rest, -1, -2)
        err = max(err, float(np.abs(got - quat_to_matrix(res["body_quat"][k])).max()))
    out["rot_err"] = err
    merged = [b.name for b in dest.pose.bones if b.name not in names]
    out["merged"] = merged
    # Arrows
    colls = bake.force_collections()
    out["force_collections"] = len(colls)
    arrows = list(colls[0].objects)
    out["arrows"] = len(arrows)
    arrow = arrows[0]
    afc = anim_compat.object_fcurves(arrow)
    out["arrow_fcurves"] = sorted({fc.data_path for fc in afc})
    out["arrow_keys"] = sorted({len(fc.keyframe_points) for fc in afc})
    force, point = res["residual_force"][:, 0], res["residual_point"][:, 0]
    mag = np.linalg.norm(force, axis=-1)
    loc_err = len_err = dir_err = 0.0
    for k, f in enumerate(np.round(frames).astype(int)):
        scene.frame_set(int(f))
        m = np.array(arrow.matrix_world)
        loc_err = max(loc_err, float(np.linalg.norm(m[:3, 3] - point[k])))
        z = m[:3, 2]
        len_err = max(len_err, abs(float(np.linalg.norm(z)) - mag[k] / 100.0))
        if mag[k] > 1.0:
            dir_err = max(dir_err, float(np.linalg.norm(z / np.linalg.norm(z) - force[k] / mag[k])))
    out.update(arrow_loc_err=loc_err, arrow_len_err=len_err, arrow_dir_err=dir_err, first_force=float(mag[0]))
    scene.frame_set(int(round(frames[0])))
    out["first_scale"] = list(arrow.matrix_world.to_scale())
    scene.rfc.show_forces = False
    out["hidden_after_toggle"] = colls[0].hide_viewport
    scene.rfc.show_forces = True
    out["shown_after_toggle"] = not colls[0].hide_viewport
    # SELF target: a new action on the original armature
    scene.rfc.bake_target = "SELF"
    assert bpy.ops.rfc.bake(job_dir=info.job_dir) == {"FINISHED"}
    out["self_action"] = obj.animation_data.action.name
    out["metrics"] = json.load(open(os.path.join(info.job_dir, "metrics.json")))
    common.result(**out)


if __name__ == "__main__":
    common.run(main)
