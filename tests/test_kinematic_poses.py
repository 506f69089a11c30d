"""Pose features <-> qpos, and the forecast metrics on hand cases."""
import numpy as np
import pytest

from core.kinematic.evaluate import angle_errors, diversity, zero_velocity
from core.kinematic.poses import PoseLayout, features, heading, moved_to, root_start, to_qpos, yaw_quat
from core.rotations import quat_mul
from kinematic_fixtures import clip_paths


def same_rotation(a, b):
    return np.abs(np.abs(np.sum(a * b, axis=-1)) - 1.0).max()


def check_round_trip(qpos, fps=30.0):
    f = features(qpos, fps)
    assert f.shape == (qpos.shape[0], PoseLayout.for_nq(qpos.shape[1]).dim)
    xy, h = root_start(qpos[0])
    back = to_qpos(f[1:], fps, xy, h)
    np.testing.assert_allclose(back[:, :3], qpos[1:, :3], atol=1e-6)
    assert same_rotation(back[:, 3:7], qpos[1:, 3:7]) < 1e-9
    np.testing.assert_array_equal(back[:, 7:], qpos[1:, 7:])  # hinges exactly
    return f


def test_round_trip_real_clip():
    from core.humanoid import build
    from core.mocap import load
    from core.reference import clip_qpos

    clip = load(clip_paths()[2])  # a walking turn: the heading moves
    qpos = clip_qpos(clip.resample(30), build(clip))
    f = check_round_trip(qpos)
    lay = PoseLayout.for_nq(qpos.shape[1])
    assert np.abs(f[:, lay.yaw_rate]).max() > 0.1  # it does turn


def test_round_trip_spinning_root_across_pi():
    rng = np.random.default_rng(0)
    n = 200
    h = np.linspace(0, 6 * np.pi, n)  # three full turns: heading wraps past +-pi
    tilt = rng.normal(scale=0.2, size=(n, 3))
    tilt_q = np.concatenate([np.ones((n, 1)), tilt / 2], axis=1)
    tilt_q /= np.linalg.norm(tilt_q, axis=1, keepdims=True)
    qpos = np.zeros((n, 7 + 5))
    qpos[:, 3:7] = quat_mul(yaw_quat(h), tilt_q)
    qpos[:, 0:3] = np.cumsum(rng.normal(size=(n, 3)), axis=0) * 0.01
    qpos[:, 7:] = rng.normal(size=(n, 5))
    f = check_round_trip(qpos)
    # features carry no heading: rotating the whole motion about z leaves them unchanged
    rot = qpos.copy()
    c, s = np.cos(1.0), np.sin(1.0)
    rot[:, 0:2] = qpos[:, 0:2] @ np.array([[c, s], [-s, c]])
    rot[:, 3:7] = quat_mul(yaw_quat(np.full(n, 1.0)), qpos[:, 3:7])
    np.testing.assert_allclose(features(rot, 30.0), f, atol=1e-9)
    assert abs(heading(yaw_quat(np.array(0.5))) - 0.5) < 1e-12


def test_moved_to_puts_the_last_frame_there_and_keeps_the_features():
    rng = np.random.default_rng(1)
    n = 40
    qpos = np.zeros((n, 7 + 3))
    qpos[:, 3:7] = yaw_quat(np.linspace(2.8, 3.6, n))  # heading crosses +-pi
    qpos[:, 0:3] = np.cumsum(rng.normal(size=(n, 3)), axis=0) * 0.03 + [5.0, -2.0, 0.9]
    qpos[:, 7:] = rng.normal(size=(n, 3))
    moved = moved_to(qpos, [0.5, 1.5], -1.0)
    xy, h = root_start(moved[-1])
    np.testing.assert_allclose(xy, [0.5, 1.5], atol=1e-12)
    assert abs((h + 1.0 + np.pi) % (2 * np.pi) - np.pi) < 1e-9
    np.testing.assert_array_equal(moved[:, 2], qpos[:, 2])
    np.testing.assert_array_equal(moved[:, 7:], qpos[:, 7:])
    np.testing.assert_allclose(features(moved, 30.0), features(qpos, 30.0), atol=1e-9)
    np.testing.assert_allclose(np.diff(moved[:, :2], axis=0).std(), np.diff(qpos[:, :2], axis=0).std(), rtol=0.5)


def test_angle_errors_hand_case():
    true = np.zeros((1, 3, 2))  # 1 window, 3 future frames, 2 hinges
    pred = np.array([[[[0.3, 0.4], [0.0, 1.0], [0.0, 2.0]]],  # distances 0.5, 1, 2
                     [[[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]]])  # distances 0, 0, 0
    mae, fae = angle_errors(pred, true)
    assert mae == pytest.approx([(3.5 / 3 + 0) / 2])
    assert fae == pytest.approx([1.0])


def test_angle_errors_wrap_around_pi():
    """A hinge that turned past pi in the simulation is near the pose feature just past -pi."""
    true = np.array([[[-np.pi + 0.05, 1.0]]])
    pred = np.array([[[[np.pi - 0.05, 1.0 + 2 * np.pi]]]])
    mae, fae = angle_errors(pred, true)
    assert mae == pytest.approx([0.1]) and fae == pytest.approx([0.1])
    assert diversity(np.stack([pred[0], pred[0] - 2 * np.pi])) == pytest.approx(0.0, abs=1e-12)


def test_zero_velocity_hand_case():
    past_qpos = np.zeros((2, 4, 7 + 2))
    past_qpos[0, -1, 7:] = [0.5, -0.5]
    past_qpos[1, -1, 7:] = [1.0, 2.0]
    pred = zero_velocity(None, past_qpos, future=3)
    assert pred.shape == (1, 2, 3, 2)
    true = np.zeros((2, 3, 2))
    true[0] = [[0.5, -0.5], [0.5, 0.5], [1.5, 0.5]]  # distances 0, 1, sqrt(2)
    mae, fae = angle_errors(pred, true)
    assert mae[0] == pytest.approx((0 + 1 + np.sqrt(2)) / 3)
    assert fae[0] == pytest.approx(np.sqrt(2))
    assert mae[1] == pytest.approx(np.sqrt(5)) and fae[1] == pytest.approx(np.sqrt(5))


def test_diversity_hand_case():
    pred = np.zeros((3, 1, 2, 2))
    pred[1, 0, :, 0] = 3.0  # sample 1 is 3 away from 0; sample 2 = sample 0
    # pairs (ordered): 0-1: 3, 1-2: 3, 0-2: 0 -> mean over the 6 ordered pairs = 12 / 6
    assert diversity(pred) == pytest.approx(2.0)
    assert diversity(pred[:1]) == 0.0
