"""The feedback base of the residual force: a PD pull of the root toward the reference.

Early in training the policy cannot balance, so episodes end in falls within a second and
most samples are spent falling. A critically damped spring on the root, toward the
reference's next frame, holds the body on the clip while the policy learns the poses; it
fades to nothing as training goes on (core.envs.config.EnvConfig.feedback_base_hz), so the
final policy stands on its own muscles and its own residual force.
"""
import numpy as np

from ..rotations import quat_conj, quat_mul
from .frames import inverse_rotate


def rotation_vector(q):
    """Axis-angle vectors (..., 3), rad, of unit quaternions q (..., 4), the short way round."""
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    return np.where(s > 1e-12, q[..., 1:] * angle / np.maximum(s, 1e-12), 2.0 * q[..., 1:])


MAX_FORCE_BODY_WEIGHTS = 1.5
"""The pull is capped at this many body weights (force) and the matching torque (the same
acceleration on the rotational DoFs): a capped spring cannot feed a simulation blow-up."""


def cap_norm(v, limit):
    """Vectors v (N, 3) scaled down to at most `limit` (N,) or scalar in length."""
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return v * np.minimum(1.0, np.asarray(limit).reshape(-1, 1) / np.maximum(n, 1e-12))


def root_feedback(qpos, qvel, target_qpos, target_qvel, inertia, hz):
    """The PD pull on free roots toward targets: world force (N, 3), N, and torque in the
    root's frame (N, 3), N m (what a free joint's rotational DoFs take).

    qpos, target_qpos (N, >=7): root position (m) and quaternion (w x y z); qvel, target_qvel
    (N, >=6): root linear velocity (world, m/s) and angular velocity (root frame, rad/s, as
    MuJoCo's free joint). inertia (N, 6): the joint-space inertia of the root's six DoFs (the
    diagonal of MuJoCo's mass matrix: kg for the first three, kg m^2 about the root's axes
    for the last three), so that every axis gets the same natural frequency hz; critically
    damped: k = I w^2, c = 2 I w. Held over one policy step of dt, c dt / I = 2 w dt must stay
    well below 2: at 1 Hz and 30 Hz it is 0.42.
    """
    w = 2 * np.pi * hz
    force = inertia[:, :3] * (w * w * (target_qpos[:, :3] - qpos[:, :3]) + 2 * w * (target_qvel[:, :3] - qvel[:, :3]))
    q, q_ref = qpos[:, 3:7], target_qpos[:, 3:7]
    angle = rotation_vector(quat_mul(quat_conj(q), q_ref))  # the turn from q to q_ref, in q's frame
    spin = inverse_rotate(quat_mul(quat_conj(q_ref), q), target_qvel[:, 3:6]) - qvel[:, 3:6]
    torque = inertia[:, 3:6] * (w * w * angle + 2 * w * spin)
    acc = MAX_FORCE_BODY_WEIGHTS * 9.81
    return cap_norm(force, acc * inertia[:, 0]), cap_norm(torque, acc * inertia[:, 3:6].mean(axis=1))
