"""Imitation reward terms: pure functions of batched arrays, each returning (N,) in [0, 1].

Shapes: N environments, B bodies, E end-effectors, H hinges. Quaternions (w, x, y, z).
"""
import numpy as np

from ..rotations import quat_conj, quat_mul


def quat_angle_sq(a, b):
    """Squared rotation angle between unit quaternions a, b (..., 4) -> (...), rad^2."""
    dot = np.clip(np.abs(np.sum(a * b, axis=-1)), 0.0, 1.0)
    return (2.0 * np.arccos(dot)) ** 2


def local_quats(xquat, parents):
    """Body orientations relative to their parent body: xquat (N, B, 4), parents (B,) (-1 root)."""
    out = xquat.copy()
    has = parents >= 0
    out[:, has] = quat_mul(quat_conj(xquat[:, parents[has]]), xquat[:, has])
    return out


def pose_term(sim_local, ref_local, k):
    """exp(-k sum_b angle(q_sim_b, q_ref_b)^2) over non-root bodies: (N, B, 4) x2 -> (N,)."""
    return np.exp(-k * quat_angle_sq(sim_local[:, 1:], ref_local[:, 1:]).sum(axis=1))


def velocity_term(sim_qvel, ref_qvel, k):
    """exp(-k |qdot_sim - qdot_ref|^2) over hinge velocities (N, H) -> (N,)."""
    return np.exp(-k * np.sum((sim_qvel - ref_qvel) ** 2, axis=1))


def end_effector_term(sim_rel, ref_rel, k):
    """exp(-k sum_e |p_sim_e - p_ref_e|^2), positions relative to the root in its heading frame (N, E, 3)."""
    return np.exp(-k * np.sum((sim_rel - ref_rel) ** 2, axis=(1, 2)))


def root_term(sim_z, ref_z, sim_quat, ref_quat, k):
    """exp(-k ((z_sim - z_ref)^2 + 0.1 angle(q_sim, q_ref)^2)): heights (N,), quats (N, 4)."""
    return np.exp(-k * ((sim_z - ref_z) ** 2 + 0.1 * quat_angle_sq(sim_quat, ref_quat)))


def root_velocity_term(sim_lin, ref_lin, sim_ang, ref_ang, k):
    """exp(-k (|v_sim - v_ref|^2 + 0.1 |w_sim - w_ref|^2)): (N, 3) each, m/s and rad/s."""
    return np.exp(-k * (np.sum((sim_lin - ref_lin) ** 2, axis=1) + 0.1 * np.sum((sim_ang - ref_ang) ** 2, axis=1)))


def com_term(sim_com, ref_com, k):
    """exp(-k |c_sim - c_ref|^2): (N, 3) -> (N,)."""
    return np.exp(-k * np.sum((sim_com - ref_com) ** 2, axis=1))


def root_xy_term(sim_xy, ref_xy, k):
    """exp(-k |xy_sim - xy_ref|^2): the root's horizontal position (N, 2), m -> (N,).
    Not in the paper: its ballet reward is blind to where on the floor the dancer is."""
    return np.exp(-k * np.sum((sim_xy - ref_xy) ** 2, axis=1))


def foot_velocity_term(sim_vel, ref_vel, k):
    """mean_f exp(-k |v_sim_f - v_ref_f|^2): the feet's horizontal world velocities (N, F, 2),
    m/s -> (N,). Where the reference's foot is planted, a sliding foot costs reward, and where
    the dancer's foot glides (a pirouette, a glissade) the simulated one may too. One kernel
    per foot, averaged: a swing foot off by 1 m/s (the kernel ~0) leaves the standing foot's
    sliding still paid for, which one kernel over both feet would not."""
    return np.exp(-k * np.sum((sim_vel - ref_vel) ** 2, axis=2)).mean(axis=1)


def foot_height_term(sim_z, ref_z, k):
    """mean_f exp(-k (z_sim_f - max(z_ref_f, 0))^2): each foot's lowest point above the floor
    (N, F), m (the reference's above its own floor: core.envs.imitation.reference_feet_heights)
    -> (N,). The feet's heights relative to the root (the end-effector term) are right for a
    foot that shuffles a centimetre over the floor under a low root; this one asks it to lift
    when the reference's does. A reference foot below its floor asks for one on it. One
    kernel per foot, averaged, as foot_velocity_term."""
    return np.exp(-k * (sim_z - np.maximum(ref_z, 0.0)) ** 2).mean(axis=1)


def heading_term(yaw_error, k):
    """exp(-k yaw_error^2): the heading difference to the reference (N,), rad -> (N,)."""
    return np.exp(-k * yaw_error ** 2)


def residual_term(residual_action, k):
    """exp(-k |a_res|^2): the residual part of the action (N, R) -> (N,), the regularizer of Eq. 3/5."""
    return np.exp(-k * np.sum(residual_action ** 2, axis=1))


def combine(terms, weights):
    """Weighted mean of named terms: ({name: (N,)}, {name: w}) -> (N,); zero weights drop out."""
    used = {n: w for n, w in weights.items() if w > 0 and n in terms}
    total = sum(used.values())
    return sum(w * terms[n] for n, w in used.items()) / total
