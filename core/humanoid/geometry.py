"""Collision shapes of the humanoid: capsules along bones, a box under each foot.

Sizes are for a 1.7 m person and scale with the figure's height.
"""
import numpy as np

from ..rotations import matrix_to_quat

RADIUS_M = {  # capsule radius per body role at 1.7 m
    "pelvis": 0.085, "spine": 0.085, "neck": 0.045, "head": 0.085, "clavicle": 0.04, "upperarm": 0.042,
    "forearm": 0.036, "hand": 0.032, "hip": 0.065, "thigh": 0.065, "shin": 0.05, "foot": 0.04,
}
MIN_SEGMENT_M = 0.01


def capsules(skel, rest, body, height_m):
    """[(from (3,), to (3,), radius)] in the body's frame for the bones its members carry."""
    scale = height_m / 1.7
    radius = RADIUS_M.get(body.role, 0.04) * scale
    origin = rest[body.joint]
    out = []
    for m in body.members:
        head = rest[m] - origin
        ends = [rest[c] - origin for c, j in enumerate(skel.joints) if j.parent == m]
        ends += [head + e for e in skel.joints[m].end_sites]
        for end in ends:
            length = np.linalg.norm(end - head)
            if length < (MIN_SEGMENT_M if m == body.joint else 2 * MIN_SEGMENT_M):
                continue
            # Pull the far end in by half a radius so the cap does not poke past the next joint.
            d = (end - head) / length
            out.append((head, end - d * min(0.5 * radius, 0.3 * length), radius))
    if not out:  # a body needs mass: a small sphere at its joint
        out.append((np.zeros(3), np.zeros(3), radius))
    return out


def foot_box(skel, rest, body, world_rot0, height_m, width_m):
    """(centre (3,), quat (4,), half sizes (3,)) of a box under the foot, in the foot's frame.

    The sole is placed from how the foot is posed in the clip's first frame: `world_rot0`
    (3, 3) is the foot joint's world rotation there, so world down in the foot frame is
    world_rot0.T @ (0, 0, -1), whatever the file's rest pose looked like.
    """
    scale = height_m / 1.7
    origin = rest[body.joint]
    pts = [np.zeros(3)]
    for m in body.members:
        pts += [rest[c] - origin for c, j in enumerate(skel.joints) if j.parent == m]
        pts += [rest[m] - origin + e for e in skel.joints[m].end_sites]
    pts = np.array(pts)
    down = world_rot0.T @ np.array([0.0, 0.0, -1.0])
    tip = pts[np.argmax(np.linalg.norm(pts, axis=1))]
    fwd = tip - down * (tip @ down)
    if np.linalg.norm(fwd) < 1e-6:  # a foot bone pointing straight down: any horizontal direction
        fwd = np.cross(down, np.eye(3)[np.argmin(np.abs(down))])
    fwd /= np.linalg.norm(fwd)
    side = np.cross(down, fwd)
    along, depth = pts @ fwd, pts @ down
    heel, toe = min(along.min(), 0.0) - 0.05 * scale, along.max() + 0.02 * scale
    top, sole = -0.02 * scale, max(depth.max() + 0.01 * scale, 0.06 * scale)
    frame = np.stack([fwd, side, down], axis=1)
    centre = frame @ np.array([(heel + toe) / 2, 0.0, (top + sole) / 2])
    half = np.array([(toe - heel) / 2, width_m * scale / 2, (sole - top) / 2])
    return centre, matrix_to_quat(frame), half
