"""Mannequin on import: one mesh per humanoid body on the bone of its name, moving with the
MuJoCo body it stands for (frames compared with mj_kinematics of the clip's qpos).

usage: python check_mannequin.py WORKDIR
"""
import os
import sys

import numpy as np

import common


def main(workdir):
    import bpy
    import mujoco

    common.use_source_tree()
    from core.humanoid import build
    from core.mocap import load
    from core.mocap.synthetic import write_walk_bvh
    from core.reference import clip_qpos
    from rfc_blender import mannequin

    bvh = write_walk_bvh(os.path.join(workdir, "walk.bvh"), frames=40)
    before = common.scene_counts()
    assert bpy.ops.rfc.import_bvh(filepath=bvh) == {"FINISHED"}
    obj = bpy.context.object
    shapes = mannequin.mannequin_of(obj)
    clip = load(bvh)
    hum = build(clip)
    qpos = clip_qpos(clip, hum)
    data = mujoco.MjData(hum.model)
    err = 0.0
    for f in (0, 17, 39):
        bpy.context.scene.frame_set(1 + f)
        data.qpos[:] = qpos[f]
        mujoco.mj_kinematics(hum.model, data)
        for o in shapes:
            bid = hum.model.body(o.parent_bone).id
            m = np.array(o.matrix_world)
            err = max(err, float(np.abs(m[:3, 3] - data.xpos[bid]).max()),
                      float(np.abs(m[:3, :3] - data.xmat[bid].reshape(3, 3)).max()))
    verts = sum(len(o.data.vertices) for o in shapes)
    common.result(shapes=len(shapes), bodies=len(hum.plan), err=err, verts=verts,
                  parent_types=sorted({o.parent_type for o in shapes}),
                  added=common.scene_counts()["objects"] - before["objects"],
                  names_match=sorted(o.parent_bone for o in shapes) == sorted(p.name for p in hum.plan))


if __name__ == "__main__":
    common.run(main)
