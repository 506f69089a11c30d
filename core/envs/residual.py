"""Residual forces (Sec. 4), one code path for the three modes.

implicit: a 6-D generalized force on the root free joint (Eq. 4-5), given in the root's
    heading frame: force (N) and torque (N m) = scale * action.
explicit: per chosen body a force in the body's frame and its point of application in the
    body's frame (Eq. 2-3), applied as a world wrench at the body's centre of mass
    (xfrc_applied: force, and torque (p - com) x f).
off: nothing (the DeepMimic baseline).
"""
import numpy as np

from ..rotations import cross3
from .frames import heading_quat, inverse_rotate, rotate

ACTION_DIMS = {"off": lambda m: 0, "implicit": lambda m: 6, "explicit": lambda m: 6 * m}


class ResidualForces:
    """Turns the residual part of actions into MuJoCo applied forces, batched over N envs."""

    def __init__(self, mode, scale, body_ids, contact_range_m, unit_n=100.0, yaw_torque=True, heading_axis=None,
                 max_lift_n=None, max_push_n=None):
        """yaw_torque: implicit mode applies the torque about the vertical axis (else drops it);
        heading_axis: the root-frame axis of the heading frame the implicit wrench is in;
        max_lift_n: implicit mode cuts the force's upward (world z) component to this (N; None: no cap);
        max_push_n: and its horizontal part's magnitude to this, its direction kept (N; None: no cap)."""
        self.mode, self.scale, self.unit = mode, float(scale), float(unit_n)
        self.max_lift = None if max_lift_n is None else float(max_lift_n)
        self.max_push = None if max_push_n is None else float(max_push_n)
        self.heading_axis = heading_axis
        # Multiplies heading-frame torques: (1, 1, 0) drops the one about the vertical.
        self.torque_mask = np.array([1.0, 1.0, 1.0 if yaw_torque else 0.0])
        self.body_ids = np.asarray(body_ids, dtype=int)
        self.contact_range = float(contact_range_m)
        self.dim = ACTION_DIMS[mode](len(self.body_ids))

    def wrenches(self, action, root_quat, xpos, xmat, xipos):
        """World forces, points and what to write into MuJoCo, for actions (N, dim).

        root_quat (N, 4); xpos/xipos (N, M, 3), xmat (N, M, 3, 3) of the explicit bodies.
        Returns dict with 'force' (N, M, 3) world N, 'point' (N, M, 3) world m (root origin
        for implicit), 'qfrc_root' (N, 6) or None, 'xfrc' (N, M, 6) or None.
        """
        n = action.shape[0]
        if self.mode == "off":
            return {"force": np.zeros((n, 0, 3)), "point": np.zeros((n, 0, 3)), "qfrc_root": None, "xfrc": None}
        if self.mode == "implicit":
            head = heading_quat(root_quat, self.heading_axis)
            force = rotate(head, self.scale * action[:, 0:3])
            if self.max_lift is not None:  # the heading frame's z is the world's: only the lift is cut
                force[:, 2] = np.minimum(force[:, 2], self.max_lift)
            if self.max_push is not None:
                push = np.linalg.norm(force[:, :2], axis=1, keepdims=True)
                force[:, :2] *= np.minimum(1.0, self.max_push / np.maximum(push, 1e-12))
            torque_world = rotate(head, self.scale * action[:, 3:6] * self.torque_mask)
            # A free joint's rotational DoFs take torque in the body's own frame.
            torque_local = inverse_rotate(root_quat, torque_world)
            return {"force": force[:, None], "point": xpos[:, :1], "torque": torque_world[:, None],
                    "qfrc_root": np.concatenate([force, torque_local], axis=1), "xfrc": None}
        a = action.reshape(n, -1, 6)
        f_local = self.scale * a[..., 0:3]
        p_local = self.contact_range * np.clip(a[..., 3:6], -1.0, 1.0)
        force = np.einsum("nmij,nmj->nmi", xmat, f_local)
        point = xpos + np.einsum("nmij,nmj->nmi", xmat, p_local)
        torque = cross3(point - xipos, force)
        return {"force": force, "point": point, "torque": torque, "qfrc_root": None,
                "xfrc": np.concatenate([force, torque], axis=2)}

    def regularized(self, action):
        """What the residual regularizer sees (N, dim): forces (and torques) in units of
        `unit_n`, and for explicit mode the contact points' offsets in metres."""
        if self.mode != "explicit":
            return action * (self.scale / self.unit)
        a = action.reshape(action.shape[0], -1, 6).copy()
        a[..., 0:3] *= self.scale / self.unit
        a[..., 3:6] = self.contact_range * np.clip(a[..., 3:6], -1.0, 1.0)
        return a.reshape(action.shape[0], -1)
