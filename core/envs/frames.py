"""Heading frames: the root's yaw alone, so that observations do not depend on where the
character faces. Quaternions (w, x, y, z), batched over leading dimensions."""
import numpy as np

from ..rotations import cross3, quat_conj, quat_mul


def heading_quat(q, axis=None):
    """Rotation about world z by the root's yaw: q (..., 4) -> (..., 4). The yaw is that of the
    root-frame `axis` (3,) (a Humanoid's heading_axis: one that stays near the horizontal);
    None is the root's x axis."""
    if axis is None or axis[0] == 1.0:
        w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
        # The yaw of the root's rotated x axis, in closed form.
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    else:
        v = rotate(q, np.broadcast_to(np.asarray(axis, dtype=float), q.shape[:-1] + (3,)))
        yaw = np.arctan2(v[..., 1], v[..., 0])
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
