"""The two parsers agree on the same take, and an AMC plays on another subject's skeleton.

CMU 01_01 exists as AMC (with 01.asf) and as cgspeed's BVH conversion; the BVH has one extra
leading frame (BVH frame k + 1 = AMC frame k). cgspeed moved a few joints when converting
(the neck and clavicles start at the thorax's head, the finger base at the hand's head), so
positions are compared where the rest offsets of the whole chain agree, and elsewhere the
difference must be exactly what the offset differences produce.
"""
import numpy as np
import pytest

from mocap_fixtures import load_shared

OFFSET_TOL_M = 1e-3


@pytest.fixture(scope="module")
def pair():
    amc = load_shared("cmu/amc/01_01.amc", "cmu/asf/01.asf")
    bvh = load_shared("cmu/bvh/01_01.bvh")
    return amc, bvh


def _parents(clip):
    return [j.parent for j in clip.skeleton.joints]


def test_same_skeleton_tree_and_frames(pair):
    amc, bvh = pair
    # The joints correspond one to one, in the same order (checked by the tree, not by names).
    assert _parents(amc) == _parents(bvh)
    assert bvh.frames == amc.frames + 1 and amc.fps == bvh.fps == 120
    assert amc.scale == pytest.approx(bvh.scale)  # both in CMU units, converted to metres


def test_world_rotations_agree(pair):
    amc, bvh = pair
    ra, _ = amc.global_transforms()
    rb, _ = bvh.global_transforms()
    rel = np.einsum("fjba,fjbc->fjac", ra, rb[1:])  # Ra^T Rb per frame and joint
    angle = np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1))
    assert angle.max() < 1e-4


def _matching_chain(amc, bvh):
    """(joints,) bool: this joint's rest offset and those of all its ancestors agree."""
    same = [np.linalg.norm(a.offset - b.offset) < OFFSET_TOL_M for a, b in zip(amc.skeleton.joints, bvh.skeleton.joints)]
    match = []
    for i, j in enumerate(amc.skeleton.joints):
        match.append(same[i] and (j.parent < 0 or match[j.parent]))
    return np.array(match)


def test_positions_agree_where_offsets_agree(pair):
    amc, bvh = pair
    match = _matching_chain(amc, bvh)
    assert match.sum() >= len(match) // 3  # the legs and the spine at least
    pa, pb = amc.joint_positions(), bvh.joint_positions()[1:]
    err = np.linalg.norm(pa[:, match] - pb[:, match], axis=-1)
    assert err.max() < 0.01


def test_offset_differences_explain_the_rest(pair):
    """p_b - p_a = sum over the chain of G_parent(k) (offset_b(k) - offset_a(k)), for every joint."""
    amc, bvh = pair
    match = _matching_chain(amc, bvh)
    assert not match.all()  # cgspeed's conversion did move some joints
    ra, pa = amc.global_transforms()
    pb = bvh.joint_positions()[1:]
    joints_a, joints_b = amc.skeleton.joints, bvh.skeleton.joints
    predicted = np.zeros_like(pa)
    for i, j in enumerate(joints_a):
        if j.parent < 0:
            continue  # the root's position comes from the data in both files
        delta = joints_b[i].offset - j.offset
        predicted[:, i] = predicted[:, j.parent] + ra[:, j.parent] @ delta
    moved = np.linalg.norm(predicted, axis=-1).max(axis=0)
    assert (moved[~match] > 0.05).all()  # the moved joints differ by a bone length, not noise
    assert np.linalg.norm(pb - pa - predicted, axis=-1).max() < 0.01


@pytest.mark.parametrize("amc,asf", [("cmu/amc/05_06.amc", "cmu/asf/08.asf"), ("cmu/amc/02_01.amc", "cmu/asf/12.asf"),
                                     ("cmu/amc/90_02.amc", "cmu/asf/08.asf")])
def test_amc_on_another_subject(amc, asf):
    """The paper builds its humanoid from subject 08 and plays clips of 05, 88, 90 on it."""
    clip = load_shared(amc, asf)
    assert 1.2 < clip.height_m() < 2.0
    heights = [clip.height_m(f) for f in range(0, clip.frames, max(1, clip.frames // 10))]
    assert max(heights) < 2.5
    assert np.isfinite(clip.joint_positions()).all()


def test_skeleton_swap_keeps_the_angles():
    """The same AMC on two skeletons: same angles, different bone lengths."""
    on_01 = load_shared("cmu/amc/05_06.amc", "cmu/asf/01.asf")
    on_08 = load_shared("cmu/amc/05_06.amc", "cmu/asf/08.asf")
    np.testing.assert_allclose(on_01.motion.angles, on_08.motion.angles, atol=1e-12)
    assert not np.allclose(on_01.skeleton.rest_positions(), on_08.skeleton.rest_positions())
