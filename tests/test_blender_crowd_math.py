"""Crowd placement (rfc_blender/crowd_math.py, numpy only): layouts keep their spacing, a placed
result starts on its place facing its direction, and the move is rigid."""
import math

import numpy as np
import pytest

from core.rotations import axis_angle_matrix, matrix_to_quat
from rfc_blender import crowd_math as cm


def fake_result(frames=20, bodies=3, yaw=0.7, start=(4.0, -2.0)):
    t = np.arange(frames) / 30.0
    rot = matrix_to_quat(axis_angle_matrix([0.0, 0.0, 1.0], yaw + 0.3 * t))
    pos = np.zeros((frames, bodies, 3))
    pos[:, :, 0] = start[0] + t[:, None]
    pos[:, :, 1] = start[1]
    pos[:, :, 2] = 0.9 + 0.1 * np.arange(bodies)
    quat = np.repeat(rot[:, None], bodies, axis=1)
    qpos = np.concatenate([pos[:, 0], rot, np.zeros((frames, 5))], axis=1)
    return {"body_pos": pos, "body_quat": quat, "residual_force": np.ones((frames, 1, 3)),
            "residual_point": pos[:, :1].copy(), "qpos": qpos}


def test_grid_and_scatter_keep_the_spacing():
    g = cm.grid_positions(7, 2.0)
    assert g.shape == (7, 2) and np.allclose(g.mean(axis=0)[0], 0.0, atol=1.0)
    d = np.linalg.norm(g[:, None] - g[None], axis=-1)[~np.eye(7, dtype=bool)]
    assert d.min() == pytest.approx(2.0)
    s = cm.scatter_positions(12, 1.5, (8.0, 6.0), seed=3)
    d = np.linalg.norm(s[:, None] - s[None], axis=-1)[~np.eye(12, dtype=bool)]
    assert d.min() >= 1.5 and (np.abs(s[:, 0]) <= 4).all() and (np.abs(s[:, 1]) <= 3).all()
    assert np.allclose(s, cm.scatter_positions(12, 1.5, (8.0, 6.0), seed=3)), "reproducible"
    with pytest.raises(ValueError, match="do not fit"):
        cm.scatter_positions(40, 3.0, (5.0, 5.0))


def test_facings():
    r = cm.facings(5, "random", seed=1)
    assert r.shape == (5,) and len(set(np.round(r, 6))) == 5
    assert np.allclose(cm.facings(2, 90), math.pi / 2)


def test_placed_result_starts_on_its_place_facing_its_direction():
    res = fake_result()
    placed = cm.place_result(res, 1.0, 2.0, math.radians(30))
    assert np.allclose(placed["body_pos"][0, 0, :2], (1.0, 2.0))
    assert cm.root_yaw(placed["body_quat"][0, 0]) == pytest.approx(math.radians(30))
    assert np.allclose(placed["body_pos"][..., 2], res["body_pos"][..., 2]), "heights kept"
    # rigid: distances between frames and bodies are unchanged, forces keep their length
    a, b = res["body_pos"].reshape(-1, 3), placed["body_pos"].reshape(-1, 3)
    assert np.allclose(np.linalg.norm(a - a[0], axis=1), np.linalg.norm(b - b[0], axis=1))
    assert np.allclose(np.linalg.norm(placed["residual_force"], axis=-1), math.sqrt(3))
    assert np.allclose(placed["residual_point"][:, 0], placed["body_pos"][:, 0])
    assert np.allclose(placed["qpos"][:, :3], placed["body_pos"][:, 0])
    # the matrix of the same placement maps the recentred motion onto the placed one
    centred = cm.place_result(res, 0.0, 0.0, 0.0)
    m = cm.placement_matrix(1.0, 2.0, math.radians(30))
    assert np.allclose(centred["body_pos"] @ m[:3, :3].T + m[:3, 3], placed["body_pos"])
