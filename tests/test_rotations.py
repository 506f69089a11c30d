"""core.rotations against hand-computed cases and against each other."""
import numpy as np
import pytest

from core import rotations as R

X, Y, Z = np.eye(3)
RNG = np.random.default_rng(7)


def _random_rotations(n):
    q = RNG.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return R.quat_to_matrix(q)


def _is_rotation(m):
    return np.allclose(m @ np.swapaxes(m, -1, -2), np.eye(3), atol=1e-12) and np.allclose(np.linalg.det(m), 1.0)


def test_quarter_turns_by_hand():
    h = np.pi / 2
    np.testing.assert_allclose(R.axis_angle_matrix(Z, h) @ X, Y, atol=1e-15)
    np.testing.assert_allclose(R.axis_angle_matrix(X, h) @ Y, Z, atol=1e-15)
    np.testing.assert_allclose(R.axis_angle_matrix(Y, h) @ Z, X, atol=1e-15)
    np.testing.assert_allclose(R.axis_angle_matrix(Z, np.pi), np.diag([-1.0, -1.0, 1.0]), atol=1e-15)
    c, s = np.cos(0.3), np.sin(0.3)
    np.testing.assert_allclose(R.axis_angle_matrix(X, 0.3), [[1, 0, 0], [0, c, -s], [0, s, c]], atol=1e-15)


def test_axis_angle_vectorized_and_arbitrary_axis():
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    angles = np.linspace(-4, 4, 9)
    m = R.axis_angle_matrix(axis, angles)
    assert m.shape == (9, 3, 3) and _is_rotation(m)
    np.testing.assert_allclose(m @ axis, np.broadcast_to(axis, (9, 3)), atol=1e-14)  # the axis stays
    np.testing.assert_allclose(R.quat_angle(R.matrix_to_quat(m)), np.abs(np.angle(np.exp(1j * angles))), atol=1e-9)


def test_chain_and_euler_compose_in_listed_order():
    a = np.array([0.3, -0.7, 1.1])
    expected = R.axis_angle_matrix(Z, a[0]) @ R.axis_angle_matrix(X, a[1]) @ R.axis_angle_matrix(Y, a[2])
    np.testing.assert_allclose(R.euler_matrix("zxy", a), expected, atol=1e-15)
    np.testing.assert_allclose(R.euler_matrix("ZXY", a), expected, atol=1e-15)
    np.testing.assert_allclose(R.chain_matrix([Z, X, Y], a), expected, atol=1e-15)
    batch = RNG.uniform(-3, 3, size=(4, 5, 3))
    out = R.euler_matrix("xyz", batch)
    assert out.shape == (4, 5, 3, 3)
    np.testing.assert_allclose(out[2, 3], R.euler_matrix("xyz", batch[2, 3]), atol=1e-15)
    assert R.chain_matrix(np.zeros((0, 3)), np.zeros((6, 0))).shape == (6, 3, 3)


def test_quaternion_of_known_rotations():
    s = np.sqrt(0.5)
    np.testing.assert_allclose(R.matrix_to_quat(R.axis_angle_matrix(Z, np.pi / 2)), [s, 0, 0, s], atol=1e-15)
    np.testing.assert_allclose(R.matrix_to_quat(np.eye(3)), [1, 0, 0, 0], atol=1e-15)
    q = R.matrix_to_quat(R.axis_angle_matrix(X, np.pi))  # w = 0: one of the other branches
    np.testing.assert_allclose(np.abs(q), [0, 1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(R.quat_to_matrix([s, 0, s, 0]), R.axis_angle_matrix(Y, np.pi / 2), atol=1e-15)


def test_quat_matrix_round_trip_all_branches():
    near_pi = [R.axis_angle_matrix(a / np.linalg.norm(a), np.pi - 1e-9) for a in RNG.normal(size=(20, 3))]
    m = np.concatenate([_random_rotations(500), np.array(near_pi), R.axis_angle_matrix(X, np.array([np.pi]))])
    q = R.matrix_to_quat(m)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12)
    assert (q[:, 0] >= 0).all()
    np.testing.assert_allclose(R.quat_to_matrix(q), m, atol=1e-9)
    q2 = RNG.normal(size=(100, 4))
    q2 /= np.linalg.norm(q2, axis=1, keepdims=True)
    back = R.matrix_to_quat(R.quat_to_matrix(q2))
    np.testing.assert_allclose(np.abs(np.sum(back * q2, axis=1)), 1.0, atol=1e-12)  # q and -q are one rotation


def test_quat_mul_matches_matrix_product_and_conj_inverts():
    a, b = _random_rotations(50), _random_rotations(50)
    qa, qb = R.matrix_to_quat(a), R.matrix_to_quat(b)
    np.testing.assert_allclose(R.quat_to_matrix(R.quat_mul(qa, qb)), a @ b, atol=1e-12)
    ident = R.quat_mul(qa, R.quat_conj(qa))
    np.testing.assert_allclose(ident, np.broadcast_to([1.0, 0, 0, 0], ident.shape), atol=1e-12)
    # the angle of the difference, as the pose reward uses it
    rel = R.quat_mul(R.quat_conj(qa), qb)
    cos = (np.trace(np.swapaxes(a, -1, -2) @ b, axis1=-2, axis2=-1) - 1) / 2
    np.testing.assert_allclose(R.quat_angle(rel), np.arccos(np.clip(cos, -1, 1)), atol=1e-6)


def test_slerp_endpoints_midpoint_and_short_way():
    qa = R.matrix_to_quat(R.axis_angle_matrix(Z, 0.2))
    qb = R.matrix_to_quat(R.axis_angle_matrix(Z, 1.4))
    np.testing.assert_allclose(R.quat_slerp(qa, qb, 0.0), qa, atol=1e-15)
    np.testing.assert_allclose(R.quat_slerp(qa, qb, 1.0), qb, atol=1e-15)
    mid = R.quat_slerp(qa, qb, 0.5)
    np.testing.assert_allclose(R.quat_to_matrix(mid), R.axis_angle_matrix(Z, 0.8), atol=1e-15)
    t = np.linspace(0, 1, 7)
    path = R.quat_slerp(np.broadcast_to(qa, (7, 4)), np.broadcast_to(qb, (7, 4)), t)
    np.testing.assert_allclose(R.quat_to_matrix(path), R.axis_angle_matrix(Z, 0.2 + 1.2 * t), atol=1e-14)
    # -qb is the same rotation: slerp still takes the short way
    np.testing.assert_allclose(R.quat_to_matrix(R.quat_slerp(qa, -qb, 0.5)), R.axis_angle_matrix(Z, 0.8), atol=1e-15)
    # nearly equal quaternions use the linear branch without dividing by ~0
    qc = R.matrix_to_quat(R.axis_angle_matrix(Z, 0.2 + 1e-10))
    out = R.quat_slerp(qa, qc, 0.5)
    assert np.isfinite(out).all() and np.linalg.norm(out) == pytest.approx(1.0)


def test_decompose_xyz_round_trip():
    angles = np.stack([RNG.uniform(-np.pi, np.pi, 300), RNG.uniform(-1.5, 1.5, 300), RNG.uniform(-np.pi, np.pi, 300)], 1)
    m = R.euler_matrix("xyz", angles)
    np.testing.assert_allclose(R.decompose_xyz(m), angles, atol=1e-9)
    # At gimbal lock (b = +-pi/2) the angles are not unique, but they rebuild the same matrix.
    locked = np.array([[0.4, np.pi / 2, -0.9], [1.0, -np.pi / 2, 0.3]])
    m_locked = R.euler_matrix("xyz", locked)
    np.testing.assert_allclose(R.euler_matrix("xyz", R.decompose_xyz(m_locked)), m_locked, atol=1e-7)


def test_twist_angle():
    for theta in (-2.5, -0.3, 0.0, 0.7, 3.0):
        assert R.twist_angle(R.axis_angle_matrix(Z, theta), Z) == pytest.approx(theta, abs=1e-12)
        # a swing about a perpendicular axis has no twist
        assert R.twist_angle(R.axis_angle_matrix(X, theta), Z) == pytest.approx(0.0, abs=1e-12)
    # swing after twist: the twist is recovered exactly (q = q_swing q_twist)
    m = R.axis_angle_matrix(X, 0.3) @ R.axis_angle_matrix(Z, 0.7)
    assert R.twist_angle(m, Z) == pytest.approx(0.7, abs=1e-12)
    axis = np.array([0.0, 0.6, 0.8])
    batch = R.axis_angle_matrix(axis, np.array([0.1, -1.0, 2.0]))
    np.testing.assert_allclose(R.twist_angle(batch, axis), [0.1, -1.0, 2.0], atol=1e-12)
