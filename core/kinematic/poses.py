"""Pose features in the humanoid's own coordinates, and back to world qpos.

qpos layout (core.reference.clip_qpos): [0:3] root position (m, world, z up), [3:7] root
quaternion (w, x, y, z), [7:] hinge angles (rad, continuous). The features of frame t are

    height     (1)  root z, metres
    rot6       (6)  root orientation without heading: the first two columns of
                    R_z(-heading_t) R_root_t (the continuous 6-D rotation of Zhou et al.)
    vel        (3)  root velocity (p_t - p_{t-1}) * fps in the heading frame of t-1, m/s
    yaw_rate   (1)  wrap(heading_t - heading_{t-1}) * fps, rad/s
    hinges     (n)  the hinge angles, radians, as in qpos

so a feature sequence carries no world position or heading: those are integrated back
from a known start (`to_qpos`). Frame 0 of a clip has no predecessor; its vel/yaw_rate
copy frame 1's. Heading = the twist of the root rotation about world z (swing-twist),
well defined while the pelvis is not upside down.
"""
from dataclasses import dataclass

import numpy as np

from ..rotations import matrix_to_quat, quat_conj, quat_mul, quat_to_matrix

ROOT_POS, ROOT_QUAT, HINGES_START = slice(0, 3), slice(3, 7), 7


@dataclass(frozen=True)
class PoseLayout:
    """Named index ranges of the feature vector for a humanoid with `n_hinges` hinges."""

    n_hinges: int

    height = slice(0, 1)
    rot6 = slice(1, 7)
    vel = slice(7, 10)
    yaw_rate = slice(10, 11)

    @property
    def hinges(self):
        return slice(11, 11 + self.n_hinges)

    @property
    def dim(self):
        return 11 + self.n_hinges

    @property
    def nq(self):
        return HINGES_START + self.n_hinges

    @classmethod
    def for_nq(cls, nq):
        return cls(n_hinges=int(nq) - HINGES_START)

    @classmethod
    def for_dim(cls, dim):
        return cls(n_hinges=int(dim) - 11)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def heading(quat):
    """Heading (...,) rad of root quaternions (..., 4): the twist angle about world z."""
    q = np.asarray(quat, float)
    return 2.0 * np.arctan2(q[..., 3], q[..., 0])


def yaw_quat(h):
    """Quaternions (..., 4) of rotations by h (...,) rad about world z."""
    h = np.asarray(h, float)
    z = np.zeros_like(h)
    return np.stack([np.cos(h / 2), z, z, np.sin(h / 2)], axis=-1)


def _rot_z(h):
    """(..., 2, 2) planar rotation by h."""
    c, s = np.cos(h), np.sin(h)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def rot6_to_matrix(r6):
    """6-D rotation (..., 6) (two columns, as stored) -> rotation matrices (..., 3, 3) (Gram-Schmidt)."""
    r6 = np.asarray(r6, float)
    a, b = r6[..., 0:3], r6[..., 3:6]
    c0 = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b - np.sum(c0 * b, axis=-1, keepdims=True) * c0
    c1 = b / np.linalg.norm(b, axis=-1, keepdims=True)
    c2 = np.cross(c0, c1)
    return np.stack([c0, c1, c2], axis=-1)


def features(qpos, fps):
    """qpos (F, nq) at `fps` Hz, F >= 2 -> features (F, layout.dim) (see module docstring)."""
    qpos = np.asarray(qpos, float)
    if qpos.ndim != 2 or qpos.shape[0] < 2:
        raise ValueError(f"features: need qpos of shape (frames >= 2, nq), got {qpos.shape}")
    layout = PoseLayout.for_nq(qpos.shape[1])
    quat = qpos[:, ROOT_QUAT] / np.linalg.norm(qpos[:, ROOT_QUAT], axis=1, keepdims=True)
    h = np.unwrap(heading(quat))
    local = quat_mul(quat_conj(yaw_quat(h)), quat)
    out = np.empty((qpos.shape[0], layout.dim))
    out[:, layout.height] = qpos[:, 2:3]
    out[:, layout.rot6] = quat_to_matrix(local)[:, :, :2].transpose(0, 2, 1).reshape(-1, 6)
    step = np.diff(qpos[:, ROOT_POS], axis=0) * fps  # (F-1, 3) world m/s
    vel = step.copy()
    vel[:, :2] = np.einsum("fji,fj->fi", _rot_z(h[:-1]), step[:, :2])  # R_z(-h_{t-1}) v
    out[1:, layout.vel] = vel
    out[0, layout.vel] = vel[0]
    yaw = _wrap(np.diff(h)) * fps
    out[1:, layout.yaw_rate] = yaw[:, None]
    out[0, layout.yaw_rate] = yaw[0]
    out[:, layout.hinges] = qpos[:, HINGES_START:]
    return out


def root_start(qpos_frame):
    """(xy (2,), heading) of one qpos frame (nq,): the start `to_qpos` integrates from."""
    q = np.asarray(qpos_frame, float)
    return q[0:2].copy(), float(heading(q[ROOT_QUAT] / np.linalg.norm(q[ROOT_QUAT])))


def moved_to(qpos, xy, new_heading):
    """qpos (F, nq) moved rigidly on the floor (turned about world z, then shifted) so that
    its last frame's root stands at `xy` (2,) m facing `new_heading` rad; heights and hinge
    angles unchanged. The features of the result equal those of qpos."""
    q = np.array(qpos, float)
    last_xy, last_heading = root_start(q[-1])
    turn = new_heading - last_heading
    q[:, 0:2] = np.einsum("ij,fj->fi", _rot_z(turn), q[:, 0:2] - last_xy) + np.asarray(xy, float)
    q[:, ROOT_QUAT] = quat_mul(yaw_quat(np.full(q.shape[0], turn)), q[:, ROOT_QUAT])
    return q


def to_qpos(feats, fps, start_xy, start_heading):
    """Integrate features (T, D) of the frames after a known frame back to world qpos (T, nq).

    start_xy (2,) and start_heading (rad) are the root's at the frame before feats[0];
    each frame's vel/yaw_rate moves the root from its predecessor. The root quaternions are
    sign-continuous, the first with w >= 0.
    """
    feats = np.asarray(feats, float)
    layout = PoseLayout.for_dim(feats.shape[1])
    dt = 1.0 / fps
    h = start_heading + np.cumsum(feats[:, layout.yaw_rate][:, 0]) * dt
    h_prev = np.concatenate([[start_heading], h[:-1]])
    disp = np.einsum("fij,fj->fi", _rot_z(h_prev), feats[:, layout.vel][:, :2]) * dt
    qpos = np.empty((feats.shape[0], layout.nq))
    qpos[:, 0:2] = np.asarray(start_xy, float) + np.cumsum(disp, axis=0)
    qpos[:, 2] = feats[:, layout.height][:, 0]
    local = matrix_to_quat(rot6_to_matrix(feats[:, layout.rot6]))
    quat = quat_mul(yaw_quat(h), local)
    sign = np.sign(np.sum(quat[1:] * quat[:-1], axis=1))
    sign[sign == 0] = 1
    sign = np.concatenate([[1.0 if quat[0, 0] >= 0 else -1.0], sign])
    qpos[:, ROOT_QUAT] = quat * np.cumprod(sign)[:, None]
    qpos[:, HINGES_START:] = feats[:, layout.hinges]
    return qpos
