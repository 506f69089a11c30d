"""Feet the file turns over (core.mocap.foot_roll): rolled back about their length, and only
where the data turns them past any ankle's range; clean clips are left bit for bit."""
import pathlib

import numpy as np
import pytest

from core.config_util import ConfigError, from_dict
from core.humanoid import HumanoidConfig, build
from core.mocap import load
from core.mocap.foot_roll import (LEVEL_FULL_SIN, ROLL_FROM_DEG, WANDERING_ROLL_DEG, foot_axis, foot_rolls, level_rolls,
                                  rollable_feet, rolled_transforms, wandering_feet)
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


def _sole_side_tilt_deg(hum, qpos):
    """(F, feet) angle of each foot box's side axis from the horizontal, degrees: 0 where the
    sole is level across (a foot rolled about its length tilts it)."""
    import mujoco

    m, d = hum.model, mujoco.MjData(hum.model)
    boxes = [int(np.flatnonzero(m.geom_bodyid == m.body(p.name).id)[0]) for p in hum.plan if p.role == "foot"]
    tilt = np.empty((len(qpos), len(boxes)))
    for t, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        tilt[t] = [np.degrees(np.arcsin(min(1.0, abs(d.geom_xmat[g].reshape(3, 3)[2, 1])))) for g in boxes]
    return tilt


def test_levelled_feet_keep_their_soles_level_across_and_move_nothing_else():
    """HumanoidConfig.level_feet on 05_06: the reference's foot boxes lie level across
    (within a few degrees where the bone is off the vertical) where the file's roll tilted
    the right one by tens of degrees; every body's position is the file's, and only the
    feet's orientations change."""
    from core.reference import clip_qpos

    clip = _ballet().resample(30)
    plain, level = build(clip), build(clip, level_feet=True)
    assert [p.level_sole for p in level.plan if p.role == "foot"] == [True, True]
    assert not any(p.level_sole for p in plain.plan)
    q_plain, q_level = clip_qpos(clip, plain), clip_qpos(clip, level)
    tilt_plain, tilt_level = _sole_side_tilt_deg(plain, q_plain), _sole_side_tilt_deg(level, q_level)
    assert np.median(tilt_plain[:, 1]) > 30, np.median(tilt_plain, axis=0)  # the right foot, as the file rolls it
    assert np.median(tilt_level, axis=0).max() < 5, np.median(tilt_level, axis=0)
    assert np.percentile(tilt_level, 90, axis=0).max() < 15, np.percentile(tilt_level, 90, axis=0)
    # the same bodies in the same places: the roll is about each foot's own bone
    ref_plain, ref_level = make_reference(clip, plain), make_reference(clip, level)
    np.testing.assert_allclose(ref_level.body_pos - ref_level.body_pos[:, :1], ref_plain.body_pos - ref_plain.body_pos[:, :1], atol=1e-9)
    feet = [k for k, p in enumerate(level.plan) if p.role == "foot"]
    others = [k for k in range(len(level.plan)) if k not in feet]
    np.testing.assert_allclose(ref_level.body_quat[:, others], ref_plain.body_quat[:, others], atol=1e-9)
    # levelling the levelled rotations again turns them by a fraction of a degree where the
    # bone is off the vertical (they face the floor already; nearer it the roll is faded in,
    # which moves the mean sole a little)
    rot, pos, _ = rolled_transforms(clip, rollable_feet(level.plan), [level.plan[k].joint for k in feet])
    for foot, roll in level_rolls(clip, [level.plan[k].joint for k in feet], rot, pos).items():
        bone = rot[:, foot] @ foot_axis(clip.skeleton, foot)
        off_vertical = np.sqrt(1 - np.minimum(bone[:, 2] ** 2, 1)) >= LEVEL_FULL_SIN
        assert off_vertical.mean() > 0.5, off_vertical.mean()  # 05_06 points its feet down in the rest
        turn = _turn_deg(np.broadcast_to(np.eye(3), roll.shape), roll)
        assert turn[off_vertical].max() < 1.0, turn[off_vertical].max()


def test_levelling_a_clean_walk_turns_its_feet_little(tmp_path):
    """On a clean walk (the synthetic one, soles level by construction) levelling is almost
    nothing: it only undoes what the file lost."""
    clip = load(write_walk_bvh(str(tmp_path / "walk.bvh"), frames=60))
    hum = build(clip, level_feet=True)
    feet = rollable_feet(hum.plan)
    rot, pos, _ = rolled_transforms(clip, feet)
    for foot, roll in level_rolls(clip, feet, rot, pos).items():
        assert _turn_deg(np.broadcast_to(np.eye(3), roll.shape), roll).max() < 3.0, clip.skeleton.joints[foot].name


def test_auto_levels_only_the_foot_whose_roll_wanders_where_it_stands(tmp_path):
    """level_feet "auto": on 05_06 only the right foot, whose roll spreads tens of degrees
    over the frames it stands in, is levelled: its reference box lies level as with
    level_feet True, and the left foot and every other body keep the plain build's
    orientations. A clean walk levels nothing; a value other than true, false or "auto" is
    refused."""
    from core.reference import clip_qpos

    clip = _ballet().resample(30)
    plain, level, auto = build(clip), build(clip, level_feet=True), build(clip, level_feet="auto")
    assert [p.name for p in auto.plan if p.level_sole] == ["rfoot"]
    feet = rollable_feet(plain.plan)
    rot, pos, _ = rolled_transforms(clip, feet)
    assert wandering_feet(clip, feet, rot, pos) == [clip.skeleton.index["rfoot"]]
    tilt_plain, tilt_auto = (_sole_side_tilt_deg(h, clip_qpos(clip, h)) for h in (plain, auto))
    right = [p.name for p in plain.plan if p.role == "foot"].index("rfoot")
    assert np.median(tilt_plain[:, right]) > 30 and np.median(tilt_auto[:, right]) < 5
    ref_plain, ref_level, ref_auto = (make_reference(clip, h) for h in (plain, level, auto))
    k_right = next(k for k, p in enumerate(auto.plan) if p.name == "rfoot")
    others = [k for k in range(len(auto.plan)) if k != k_right]
    np.testing.assert_allclose(ref_auto.body_quat[:, others], ref_plain.body_quat[:, others], atol=1e-9)
    np.testing.assert_allclose(ref_auto.body_quat[:, k_right], ref_level.body_quat[:, k_right], atol=1e-9)

    walk = load(write_walk_bvh(str(tmp_path / "walk.bvh"), frames=60))
    assert not any(p.level_sole for p in build(walk, level_feet="auto").plan)
    assert WANDERING_ROLL_DEG > 22  # above every foot of a clean bench clip (foot_roll's docstring)
    with pytest.raises(ConfigError, match='level_feet: .yes. is not true, false or "auto"'):
        from_dict(HumanoidConfig, {"level_feet": "yes"}, "humanoid")  # as a job's config.json is read
