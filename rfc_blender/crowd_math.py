"""Crowd placement and the rigid moves of a synthesized result: numpy, no bpy.

A synthesized motion starts where its stretch of the data was (world position from the
data, facing wherever the performer faced). A crowd character k gets a placement
(x_k, y_k, facing phi_k): its result is first *recentred* (the root's start moved to the
origin, its start heading, the yaw of the root body, turned to 0 = the rig's rest facing),
then moved by the placement. The placement is also the armature object's transform, so
the baked keys (object space) are the recentred motion and the character can be moved
later by moving its object.
"""
import math

import numpy as np

from .engine import rotations


def grid_positions(count, spacing):
    """count (x, y) points on a square-ish grid `spacing` apart, centred on the origin."""
    cols = max(1, int(math.ceil(math.sqrt(count))))
    rows = int(math.ceil(count / cols))
    pts = [((k % cols) - (cols - 1) / 2.0, (k // cols) - (rows - 1) / 2.0) for k in range(count)]
    return np.asarray(pts, float).reshape(-1, 2) * float(spacing)


def scatter_positions(count, spacing, area, seed=0, tries=30):
    """count points in the area (width, depth) centred on the origin, each at least `spacing`
    from every other (dart throwing, reproducible with `seed`). ValueError when they do not fit."""
    w, d = float(area[0]), float(area[1])
    rng = np.random.default_rng(seed)
    pts = []
    for _ in range(count):
        for _attempt in range(tries * max(1, count)):
            p = rng.uniform((-w / 2, -d / 2), (w / 2, d / 2))
            if all(np.hypot(*(p - q)) >= spacing for q in pts):
                pts.append(p)
                break
        else:
            raise ValueError(f"{count} characters at least {spacing:g} m apart do not fit in {w:g} x {d:g} m: "
                             "make the area larger or the spacing smaller")
    return np.asarray(pts, float).reshape(-1, 2)


def facings(count, facing, seed=0):
    """Facing angles (radians) of count characters: facing 'random' (uniform, from seed) or degrees."""
    if isinstance(facing, str) and facing.lower() == "random":
        return np.random.default_rng([seed, 7]).uniform(-np.pi, np.pi, size=count)
    return np.full(count, math.radians(float(facing)))


def placement_matrix(x, y, phi, z=0.0, scale=(1.0, 1.0, 1.0)):
    """4x4 T(x, y, z) Rz(phi) S(scale): the armature object's transform."""
    c, s = math.cos(phi), math.sin(phi)
    m = np.eye(4)
    m[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) * np.asarray(scale, float)
    m[:3, 3] = (x, y, z)
    return m


def root_yaw(quat):
    """Heading (radians) of a wxyz quaternion: the yaw of its x axis in the ground plane."""
    x_axis = rotations.quat_to_matrix(np.asarray(quat, float))[..., :, 0]
    return float(np.arctan2(x_axis[1], x_axis[0]))


def _zrot_quat(angle):
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def move_result(result, angle, offset):
    """A copy of a result dict turned by `angle` about z and shifted by offset (x, y): body
    poses, residual forces and points, root of qpos."""
    c, s = math.cos(angle), math.sin(angle)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    t = np.array([offset[0], offset[1], 0.0])
    out = dict(result)
    out["body_pos"] = np.asarray(result["body_pos"], float) @ rz.T + t
    q = np.asarray(result["body_quat"], float)
    out["body_quat"] = rotations.quat_mul(np.broadcast_to(_zrot_quat(angle), q.shape), q)
    if np.asarray(result["residual_force"]).size:
        out["residual_force"] = np.asarray(result["residual_force"], float) @ rz.T
        out["residual_point"] = np.asarray(result["residual_point"], float) @ rz.T + t
    if "qpos" in result:
        qpos = np.array(result["qpos"], float)
        qpos[:, :3] = qpos[:, :3] @ rz.T + t
        qpos[:, 3:7] = rotations.quat_mul(np.broadcast_to(_zrot_quat(angle), qpos[:, 3:7].shape), qpos[:, 3:7])
        out["qpos"] = qpos
    return out


def place_result(result, x, y, phi):
    """The result recentred (start root at the origin, start heading 0) and then placed at
    (x, y) facing phi: the world motion of a character whose object transform is
    placement_matrix(x, y, phi)."""
    yaw0 = root_yaw(np.asarray(result["body_quat"], float)[0, 0])
    turned = move_result(result, -yaw0, (0.0, 0.0))
    c0 = np.asarray(turned["body_pos"])[0, 0]
    centred = move_result(turned, 0.0, (-c0[0], -c0[1]))
    return move_result(centred, phi, (x, y))
