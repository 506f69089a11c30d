"""Heading frames: the root's yaw alone, so that observations do not depend on where the
character faces. Quaternions (w, x, y, z), batched over leading dimensions."""
import numpy as np

from ..rotations import cross3, quat_conj, quat_mul


def heading_quat(q):
    """Rotation about world z by the root's yaw: q (..., 4) -> (..., 4)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    # The yaw of the root's rotated x axis.
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    out = np.zeros(q.shape)
    out[..., 0], out[..., 3] = np.cos(yaw / 2), np.sin(yaw / 2)
    return out


def heading_difference(head_from, head_to):
    """Yaw (rad, in [-pi, pi]) from one heading to another: heading quaternions (..., 4), as
    heading_quat gives (callers usually have the humanoid's already)."""
    # Both are rotations about z, so their difference is (cos(a/2), 0, 0, sin(a/2)).
    rel = quat_mul(quat_conj(head_from), head_to)
    return np.mod(2.0 * np.arctan2(rel[..., 3], rel[..., 0]) + np.pi, 2 * np.pi) - np.pi


def rotate(q, v):
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4): v + 2w (u x v) + 2 u x (u x v)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * cross3(u, v)
    return v + w * t + cross3(u, t)


def inverse_rotate(q, v):
    """Rotate vectors v (..., 3) by the inverse of q (..., 4)."""
    return rotate(quat_conj(q), v)
