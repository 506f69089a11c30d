"""How high each foot's box is above the floor, from its body's world pose alone: what the
foot-height reward term compares between the simulation and the reference. The rule is
core.reference.lowest_geom_z's for a box (box_bottom_z), on batched body poses instead of an
MjData, so that a reference (body_pos, body_quat) and a batch of simulations (xpos, xmat) are
measured alike."""
import mujoco
import numpy as np

from ..reference import box_bottom_z


def quat_z_row(q):
    """Third row of the rotation matrix of unit quaternions q (..., 4) (w, x, y, z) -> (..., 3):
    the world z of the body's local axes."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)


class FootBoxes:
    """The box of each foot body (the humanoid builder gives each foot one: core.humanoid.builder)."""

    def __init__(self, model, foot_body_ids):
        boxes = []
        for body in foot_body_ids:
            ids = np.flatnonzero((model.geom_bodyid == body) & (model.geom_type == mujoco.mjtGeom.mjGEOM_BOX))
            if not len(ids):
                raise ValueError(f"foot body {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(body))!r} "
                                 "has no box geom: the foot-height term measures a box")
            boxes.append(int(ids[0]))
        self.local_pos = model.geom_pos[boxes].copy()  # (F, 3) box centre in its body's frame, m
        local_rot = np.zeros((len(boxes), 9))
        for k, g in enumerate(boxes):
            mujoco.mju_quat2Mat(local_rot[k], model.geom_quat[g])
        self.local_rot = local_rot.reshape(-1, 3, 3)  # (F, 3, 3) box axes in its body's frame
        self.half = model.geom_size[boxes].copy()  # (F, 3) half-sizes, m

    def lowest_z(self, body_z, body_z_row):
        """World z (m) of each foot box's lowest corner: body_z (..., F) the foot bodies' origin
        heights, body_z_row (..., F, 3) the third rows of their world rotations -> (..., F)."""
        centre = body_z + np.einsum("...fj,fj->...f", body_z_row, self.local_pos)
        box_z_row = np.einsum("...fj,fjk->...fk", body_z_row, self.local_rot)
        return box_bottom_z(centre, box_z_row, self.half)
