"""Rotation math on numpy arrays: matrices (..., 3, 3) and quaternions (..., 4) as (w, x, y, z).

All angles are radians. Every function is vectorized over leading dimensions.
"""
import numpy as np

AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}


def axis_angle_matrix(axis, angle):
    """Rotation matrices about a fixed unit `axis` (3,) by `angle` (...,) -> (..., 3, 3) (Rodrigues)."""
    axis = np.asarray(axis, dtype=float)
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle)[..., None, None], np.sin(angle)[..., None, None]
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def chain_matrix(axes, angles):
    """Product R(a1, q1) @ R(a2, q2) @ ... for axes (k, 3) and angles (..., k) -> (..., 3, 3).

    This is how MuJoCo composes the hinge joints of one body, and how BVH composes the
    rotation channels of one joint (in the order they are listed).
    """
    angles = np.asarray(angles, dtype=float)
    out = np.broadcast_to(np.eye(3), angles.shape[:-1] + (3, 3)).copy()
    for i, axis in enumerate(np.asarray(axes, dtype=float)):
        out = out @ axis_angle_matrix(axis, angles[..., i])
    return out


def euler_matrix(order, angles):
    """Intrinsic Euler rotation for `order` such as "zxy": R = R_z(a0) R_x(a1) R_y(a2); angles (..., 3)."""
    return chain_matrix([AXES[c] for c in order.lower()], angles)


def matrix_to_quat(m):
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4), w >= 0 (Shepperd's method)."""
    m = np.asarray(m, dtype=float)
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cands = np.stack([
        1.0 + tr,
        1.0 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
        1.0 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
        1.0 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
    ], axis=-1)
    best = np.argmax(cands, axis=-1)
    q = np.empty(m.shape[:-2] + (4,))
    w = np.stack([
        cands[..., 0],
        m[..., 2, 1] - m[..., 1, 2],
        m[..., 0, 2] - m[..., 2, 0],
        m[..., 1, 0] - m[..., 0, 1]], axis=-1)
    x = np.stack([
        m[..., 2, 1] - m[..., 1, 2],
        cands[..., 1],
        m[..., 0, 1] + m[..., 1, 0],
        m[..., 0, 2] + m[..., 2, 0]], axis=-1)
    y = np.stack([
        m[..., 0, 2] - m[..., 2, 0],
        m[..., 0, 1] + m[..., 1, 0],
        cands[..., 2],
        m[..., 1, 2] + m[..., 2, 1]], axis=-1)
    z = np.stack([
        m[..., 1, 0] - m[..., 0, 1],
        m[..., 0, 2] + m[..., 2, 0],
        m[..., 1, 2] + m[..., 2, 1],
        cands[..., 3]], axis=-1)
    for i, v in enumerate((w, x, y, z)):
        mask = best == i
        q[mask] = v[mask]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return q * np.where(q[..., :1] < 0, -1.0, 1.0)


def quat_to_matrix(q):
    """Unit quaternions (..., 4) (w, x, y, z) -> rotation matrices (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def cross3(a, b):
    """a x b over the last axis of (..., 3) arrays; np.cross does the same at several times the
    cost for the small batches of the environment step (axis handling per call)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def quat_mul(a, b):
    """Hamilton product a * b of quaternions (..., 4)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    aw, av = a[..., :1], a[..., 1:]
    bw, bv = b[..., :1], b[..., 1:]
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    v = aw * bv + bw * av + cross3(av, bv)
    return np.concatenate([w, v], axis=-1)


def quat_conj(q):
    """Conjugate (= inverse for unit quaternions) of (..., 4)."""
    return np.asarray(q, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def quat_angle(q):
    """Rotation angle in [0, pi] of unit quaternions (..., 4)."""
    w = np.clip(np.abs(np.asarray(q)[..., 0]), 0.0, 1.0)
    return 2.0 * np.arccos(w)


def quat_slerp(a, b, t):
    """Spherical interpolation between unit quaternions a, b (..., 4) at fractions t (...,)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-8
    safe = np.where(small, 1.0, sin_theta)
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    wb = np.where(small, t, np.sin(t * theta) / safe)
    q = wa * a + wb * b
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def decompose_xyz(m):
    """Angles (a, b, c) with m = R_x(a) R_y(b) R_z(c); m (..., 3, 3) -> (..., 3).

    Near b = +-pi/2 (gimbal lock) a and c are not unique; the product is still exact.
    """
    sb = np.clip(m[..., 0, 2], -1.0, 1.0)
    b = np.arcsin(sb)
    a = np.arctan2(-m[..., 1, 2], m[..., 2, 2])
    c = np.arctan2(-m[..., 0, 1], m[..., 0, 0])
    return np.stack([a, b, c], axis=-1)


def twist_angle(m, axis):
    """Angle of the twist of rotations m (..., 3, 3) about the unit `axis` (3,) (swing-twist split)."""
    q = matrix_to_quat(m)
    proj = q[..., 1:] @ np.asarray(axis, dtype=float)
    return 2.0 * np.arctan2(proj, q[..., 0])
