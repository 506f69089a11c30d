"""rig_math without Blender: the armature <-> core conversion against a numpy model of
Blender's pose evaluation (M_j = M_parent @ B_parent^-1 @ B_j @ L_j)."""
import sys

import numpy as np
import pytest

from blender.runner import ROOT

if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from core.mocap import Clip, Joint, Motion, Skeleton  # noqa: E402
from core.rotations import axis_angle_matrix, quat_to_matrix  # noqa: E402
from rfc_blender import rig_math  # noqa: E402


def _random_rotation(rng, n=None):
    q = rng.normal(size=(4,) if n is None else (n, 4))
    return quat_to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True))


def _toy_clip(frames=7, seed=0):
    """root (translating) -> spine -> (arm with a translating joint, leg with one hinge)."""
    rng = np.random.default_rng(seed)
    ax = np.eye(3)
    joints = [
        Joint("root", -1, np.array([0.1, 0.2, 0.9]), ax[[2, 0, 1]], ("rz", "rx", "ry"), has_translation=True),
        Joint("spine", 0, np.array([0.0, 0.0, 0.0]), ax, ("rx", "ry", "rz")),
        Joint("arm", 1, np.array([0.3, 0.0, 0.2]), ax[[1, 2]], ("ry", "rz"), has_translation=True,
              end_sites=[np.array([0.25, 0.0, 0.0])]),
        Joint("leg", 1, np.array([0.0, 0.1, -0.4]), np.array([[0.6, 0.8, 0.0]]), ("hinge",),
              end_sites=[np.array([0.0, 0.0, -0.4])]),
    ]
    skel = Skeleton(joints)
    angles = np.cumsum(rng.normal(scale=0.6, size=(frames, skel.ndof)), axis=0)
    trans = np.broadcast_to(np.array([j.offset for j in joints]), (frames, 4, 3)).copy()
    trans[:, 0] += rng.normal(scale=0.3, size=(frames, 3))
    trans[:, 2] += rng.normal(scale=0.05, size=(frames, 3))
    return Clip(skel, Motion(angles, trans), 30.0, "toy")


def _rest_mats(rng, heads):
    mats = np.tile(np.eye(4), (len(heads), 1, 1))
    mats[:, :3, :3] = _random_rotation(rng, len(heads))
    mats[:, :3, 3] = heads
    return mats


def _blender_fk(rest, parents, quats, locs):
    """Armature-space pose matrices (F, J, 4, 4) as Blender evaluates pose bones."""
    f, j = quats.shape[:2]
    basis = np.tile(np.eye(4), (f, j, 1, 1))
    basis[..., :3, :3] = quat_to_matrix(quats)
    basis[..., :3, 3] = locs
    out = np.empty_like(basis)
    for i, p in enumerate(parents):
        if p < 0:
            out[:, i] = rest[i] @ basis[:, i]
        else:
            out[:, i] = out[:, p] @ np.linalg.inv(rest[p]) @ rest[i] @ basis[:, i]
    return out


def test_pose_basis_reproduces_joint_positions_on_any_rest_orientation():
    clip = _toy_clip()
    rest = _rest_mats(np.random.default_rng(1), clip.skeleton.rest_positions())
    quats, locs = rig_math.pose_basis(clip, rest[:, :3, :3], rest[:, :3, 3])
    parents = [j.parent for j in clip.skeleton.joints]
    posed = _blender_fk(rest, parents, quats, locs)
    rot, pos = clip.global_transforms()
    np.testing.assert_allclose(posed[..., :3, 3], pos, atol=1e-9)
    np.testing.assert_allclose(posed[..., :3, :3], rot @ rest[:, :3, :3], atol=1e-9)
    assert np.all(locs[:, [1, 3]] == 0), "no location keys where the joint does not translate"
    assert np.all(np.sum(quats[1:] * quats[:-1], axis=-1) >= 0), "quaternions continuous in time"


def test_clip_from_pose_inverts_pose_basis_with_an_object_transform():
    clip = _toy_clip(frames=9, seed=3)
    rng = np.random.default_rng(4)
    rest = _rest_mats(rng, clip.skeleton.rest_positions())
    quats, locs = rig_math.pose_basis(clip, rest[:, :3, :3], rest[:, :3, 3])
    parents = [j.parent for j in clip.skeleton.joints]
    posed = _blender_fk(rest, parents, quats, locs)
    world = np.eye(4)
    world[:3, :3] = 2.0 * axis_angle_matrix([0.0, 0.0, 1.0], 0.7)
    world[:3, 3] = [1.0, -2.0, 0.5]
    tails = rest[:, :3, 3] + 0.1
    out = rig_math.clip_from_pose(clip.skeleton.names, parents, rest, posed, 30.0, world, tails)
    expected = clip.joint_positions() @ world[:3, :3].T + world[:3, 3]
    np.testing.assert_allclose(out.joint_positions(), expected, atol=1e-9)
    assert [j.has_translation for j in out.skeleton.joints] == [True, False, True, False]
    assert all(j.dof_names == ("rx", "ry", "rz") for j in out.skeleton.joints)
    assert [len(j.end_sites) for j in out.skeleton.joints] == [0, 0, 1, 1], "tails of leaf bones"
    np.testing.assert_allclose(out.skeleton.joints[2].end_sites[0], world[:3, :3] @ [0.1, 0.1, 0.1], atol=1e-12)
    assert np.abs(np.diff(out.motion.angles, axis=0)).max() < np.pi, "angles unwrapped in time"


def test_bone_layout_points_at_children_end_sites_or_parent_direction():
    clip = _toy_clip()
    heads, tails = rig_math.bone_layout(clip.skeleton)
    off = {j.name: j.offset for j in clip.skeleton.joints}
    # root: its only child (spine) sits on its head -> a default length straight up
    assert np.allclose(tails[0] - heads[0], [0, 0, np.linalg.norm(tails[0] - heads[0])])
    np.testing.assert_allclose(tails[1] - heads[1], off["arm"])          # first child with length
    np.testing.assert_allclose(tails[2] - heads[2], [0.25, 0.0, 0.0])   # end site
    lengths = np.linalg.norm(tails - heads, axis=1)
    assert lengths.min() >= 10 * rig_math.MIN_BONE_LENGTH


def test_zero_length_leaf_follows_parent_direction():
    ax = np.eye(3)
    skel = Skeleton([Joint("a", -1, np.zeros(3), ax, ("x", "y", "z")),
                     Joint("b", 0, np.array([1.0, 0.0, 0.0]), ax, ("x", "y", "z"))])
    heads, tails = rig_math.bone_layout(skel)
    d = tails[1] - heads[1]
    assert d[0] > 0 and np.allclose(d[1:], 0)


@pytest.mark.parametrize("fps, expected", [
    (120.0, (120, 1.0)), (30, (30, 1.0)), (23.976, (24, 1.001)), (29.97, (30, 1.001)),
    (59.94, (60, 1.001)), (25.0, (25, 1.0))])
def test_blender_fps(fps, expected):
    got = rig_math.blender_fps(fps)
    assert got[0] == expected[0] and abs(got[1] - expected[1]) < 1e-9


def test_blender_fps_odd_rate_is_exact():
    fps, base = rig_math.blender_fps(33.3333)
    assert isinstance(fps, int) and abs(fps / base - 33.3333) < 1e-9


def test_non_uniform_object_scale_is_refused():
    with pytest.raises(ValueError, match="non-uniform"):
        rig_math.world_scale(np.diag([1.0, 2.0, 1.0, 1.0]))


def test_continuous_quats_flips_sign_only():
    q = np.array([[1.0, 0, 0, 0], [-0.99, -0.1, 0, 0], [0.98, 0.2, 0, 0]])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    out = rig_math.continuous_quats(q)
    assert np.all(np.sum(out[1:] * out[:-1], axis=1) > 0)
    np.testing.assert_allclose(np.abs(out), np.abs(q))
