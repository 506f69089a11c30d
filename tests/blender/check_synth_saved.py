"""Open the .blend that `batch.py ... bake-synth ... bake-crowd ... save` wrote and measure it.

usage: python check_synth_saved.py FILE.blend JOB_DIR SEED SECONDS
Reports: how far the baked armature's evaluated bones are from the synthesized result (at
every result frame, sub-frames included), the crowd's collection, characters, shared mesh
data, start positions against their objects' placement, spacing and how different their
motions are.
"""
import os

import numpy as np

import common


def evaluated_heads(obj, names, frames):
    """World heads (F, len(names), 3) of obj's bones at (fractional) scene frames."""
    import bpy

    scene = bpy.context.scene
    order = [obj.pose.bones.find(n) for n in names]
    assert min(order) >= 0
    n = len(obj.pose.bones)
    buf = np.empty(16 * n, dtype=np.float32)
    out = np.empty((len(frames), len(names), 3))
    for k, f in enumerate(frames):
        whole = int(np.floor(f))
        scene.frame_set(whole, subframe=float(f - whole))
        ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        ev.pose.bones.foreach_get("matrix", buf)
        mats = buf.reshape(n, 4, 4).transpose(0, 2, 1)[order]
        w = np.array(ev.matrix_world)
        out[k] = mats[:, :3, 3] @ w[:3, :3].T + w[:3, 3]
    return out


def main(path, job_dir, seed, seconds):
    import bpy

    common.use_source_tree()
    from rfc_blender import bake, synth_jobs, synthesis

    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    out = {}
    res = bake.load_result(job_dir, path=synth_jobs.result_path(job_dir, int(seed), float(seconds)))
    names = res["body_names"]
    baked = [o for o in bpy.data.objects if synthesis.SEED_PROP in o and synthesis.CROWD_TAG not in o]
    out["baked"] = [o.name for o in baked]
    frames = bake.result_frames(res, synthesis.synth_meta(bpy.context), scene)
    heads = evaluated_heads(baked[0], names, frames)
    out["synth_pos_err_mm"] = float(np.linalg.norm(heads - res["body_pos"], axis=-1).max() * 1000)
    out["synth_frames"] = [int(res["body_pos"].shape[0]), float(frames[0]), float(frames[-1])]
    out["synth_arrows"] = sorted(c.name for c in bpy.data.collections if bake.FORCES_TAG in c)
    crowds = [c for c in bpy.data.collections if synthesis.CROWD_TAG in c]
    out["crowds"] = [c.name for c in crowds]
    coll = crowds[0]
    arms = sorted((o for o in coll.objects if o.type == "ARMATURE"), key=lambda o: o.name)
    out["characters"] = [o.name for o in arms]
    out["character_collections"] = sorted({c.name for o in coll.objects for c in o.users_collection})
    rig = bpy.data.objects[arms[0].name.split("_crowd_")[0]]
    rig_meshes = sorted(c.data.name for c in rig.children if c.type == "MESH")
    out["rig_meshes"] = len(rig_meshes)
    out["meshes_shared"] = all(sorted(c.data.name for c in a.children if c.type == "MESH") == rig_meshes for a in arms)
    out["armature_data_shared"] = all(a.data == rig.data for a in arms)
    out["mesh_users"] = min(bpy.data.meshes[m].users for m in rig_meshes)
    out["seeds"] = [int(a[synthesis.SEED_PROP]) for a in arms]
    out["actions"] = [a.animation_data.action.name for a in arms]
    locs = np.array([list(a.matrix_world.translation)[:2] for a in arms])
    d = np.linalg.norm(locs[:, None] - locs[None], axis=-1)
    out["min_spacing"] = float(d[~np.eye(len(arms), dtype=bool)].min())
    # Each character's root at the first frame stands on its object's place.
    starts, paths = [], []
    f0 = float(frames[0])
    for a in arms:
        h = evaluated_heads(a, [names[0]], [f0, f0 + 0.5 * (frames[-1] - f0), float(frames[-1])])
        starts.append(float(np.linalg.norm(h[0, 0, :2] - np.array(a.matrix_world.translation)[:2])))
        inv = np.linalg.inv(np.array(a.matrix_world))
        paths.append(h[:, 0] @ inv[:3, :3].T + inv[:3, 3])  # object space: the recentred motion
    out["start_offset_m"] = max(starts)
    # different motions: the object-space root paths (placement undone) differ between characters
    diffs = [float(np.abs(paths[i] - paths[j]).max()) for i in range(len(arms)) for j in range(i + 1, len(arms))]
    out["motion_diff_m"] = min(diffs)
    common.result(**out)


if __name__ == "__main__":
    common.run(main)
