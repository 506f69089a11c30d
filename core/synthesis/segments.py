"""Reference quantities of a qpos trajectory (a forecast segment or a data clip) by kinematics."""
import mujoco
import numpy as np

from ..reference import Reference, finite_velocities


def reference_from_qpos(humanoid, qpos, fps, data=None):
    """Reference (body poses, end effectors, COM, qvel) of qpos (T, nq) by kinematics."""
    model = humanoid.model
    data = data or mujoco.MjData(model)
    ids = humanoid.body_ids
    t = qpos.shape[0]
    body_pos, body_quat, com = np.empty((t, len(ids), 3)), np.empty((t, len(ids), 4)), np.empty((t, 3))
    for k in range(t):
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        body_pos[k], body_quat[k], com[k] = data.xpos[ids], data.xquat[ids], data.subtree_com[ids[0]]
    ee = humanoid.end_effectors
    return Reference(fps=float(fps), qpos=np.asarray(qpos, float), qvel=finite_velocities(model, qpos, 1.0 / fps),
                     body_pos=body_pos, body_quat=body_quat, ee_pos=body_pos[:, ee], com=com,
                     lowest_root_z=float(qpos[:, 2].min()), z_shift_m=0.0,
                     body_names=[p.name for p in humanoid.plan], ee_names=[humanoid.plan[i].name for i in ee])
