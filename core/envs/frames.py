"""Heading frames: the root's yaw alone, so that observations do not depend on where the
character faces. Quaternions (w, x, y, z), batched over leading dimensions."""
import numpy as np

from ..rotations import quat_conj, quat_mul


def heading_quat(q):
    """Rotation about world z by the root's yaw: q (..., 4) -> (..., 4)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    # The yaw of the root's rotated x axis.
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    out = np.zeros(q.shape)
    out[..., 0], out[..., 3] = np.cos(yaw / 2), np.sin(yaw / 2)
    return out


def rotate(q, v):
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    qv = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    return quat_mul(quat_mul(q, qv), quat_conj(q))[..., 1:]


def inverse_rotate(q, v):
    """Rotate vectors v (..., 3) by the inverse of q (..., 4)."""
    return rotate(quat_conj(q), v)
