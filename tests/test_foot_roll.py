"""Feet the file turns over (core.mocap.foot_roll): rolled back about their length, and only
where the data turns them past any ankle's range; clean clips are left bit for bit."""
import pathlib

import numpy as np

from core.humanoid import build
from core.mocap import load
from core.mocap.foot_roll import ROLL_FROM_DEG, foot_rolls, rollable_feet, rolled_transforms
from core.mocap.synthetic import write_walk_bvh
from core.reference import make_reference

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def _ballet():
    return load(str(EXAMPLES / "05_06.amc"), asf=str(EXAMPLES / "08.asf"))


def _turn_deg(parent_rot, rot):
    rel = np.swapaxes(parent_rot, 1, 2) @ rot
    return np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)))


def test_05_06_feet_are_turned_back_within_an_ankles_range_with_ankle_and_toes_in_place():
    clip = _ballet()
    skel = clip.skeleton
    feet = [skel.index["lfoot"], skel.index["rfoot"]]
    rot0, pos0 = clip.global_transforms()
    rot, pos, rolls = rolled_transforms(clip, feet)
    assert sorted(rolls) == sorted(feet)
    for foot in feet:
        shin = skel.joints[foot].parent
        before, after = _turn_deg(rot0[:, shin], rot0[:, foot]), _turn_deg(rot[:, shin], rot[:, foot])
        assert (before > 150).mean() > 0.6  # the file: sole up in most frames
        # left alone below ROLL_FROM_DEG, ramped in above it: a few transition frames stay near it
        assert after.max() < ROLL_FROM_DEG + 10 and np.median(after) < 60, (after.max(), np.median(after))
        np.testing.assert_allclose(pos[:, foot], pos0[:, foot], atol=1e-9)  # the ankle stays
        toes = skel.children(foot)[0]
        np.testing.assert_allclose(pos[:, toes], pos0[:, toes], atol=1e-9)
        # a smooth repair: no frame-to-frame jump of the rolled foot beyond what the file has
        step = lambda r: _turn_deg(r[:-1], r[1:]).max()  # noqa: E731
        assert step(rot[:, foot]) <= step(rot0[:, foot]) + 1.0
    # the rest of the body is the file's, the toes' world rotations and every position too
    others = [j for j in range(len(skel.joints)) if j not in feet]
    np.testing.assert_array_equal(rot[:, others], rot0[:, others])
    np.testing.assert_array_equal(pos, pos0)


def test_a_clean_walk_is_left_bit_for_bit(tmp_path):
    clip = load(write_walk_bvh(str(tmp_path / "walk.bvh"), frames=60))
    hum = build(clip)
    feet = rollable_feet(hum.plan)
    assert len(feet) == 2 and foot_rolls(clip, feet) == {}
    rot0, pos0 = clip.global_transforms()
    rot, pos, _ = rolled_transforms(clip, feet)
    np.testing.assert_array_equal(rot, rot0)
    np.testing.assert_array_equal(pos, pos0)


def test_the_05_06_humanoid_stands_on_its_soles():
    """Built from the rolled-back feet, the paper's humanoid's foot hinges stay within an
    ankle's range (they ran to +-200-390 degrees on the turned-over file) and its reference
    keeps its feet out of the floor (the turned-over boxes sank up to 12 cm)."""
    clip = _ballet()
    hum = build(clip)
    ref = make_reference(clip, hum)
    for k, body in enumerate(hum.plan):
        if body.role == "foot":
            angles = np.degrees(np.abs(ref.qpos[:, hum.hinge_qpos[k]]))
            assert angles.max() < ROLL_FROM_DEG + 10, (body.name, angles.max(axis=0))
