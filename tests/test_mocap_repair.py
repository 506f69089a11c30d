"""Glitch repair: flips faster than a joint can turn are blended over; real motion is kept."""
import numpy as np
import pytest

from conftest import mocap
from core.config_util import ConfigError
from core.mocap import load
from core.mocap.clip import Clip, Motion
from core.mocap.repair import RepairConfig, repair_glitches
from core.training import resolve


def walk(tmp_path, frames=240, fps=120.0):
    from core.mocap.synthetic import write_walk_bvh

    path = tmp_path / "walk.bvh"
    write_walk_bvh(path, frames=frames, fps=fps)
    return load(path)


def with_angles(clip, angles):
    return Clip(clip.skeleton, Motion(angles, clip.motion.translations.copy()), clip.fps, clip.source, clip.up_axis,
                clip.units, clip.scale)


def local_steps_deg_s(clip):
    L = clip.local_rotations()
    rel = np.einsum("fjba,fjbc->fjac", L[:-1], L[1:])
    return np.degrees(np.arccos(np.clip((np.trace(rel, axis1=2, axis2=3) - 1) / 2, -1, 1))) * clip.fps


def test_a_clean_clip_is_left_alone(tmp_path):
    clip = walk(tmp_path)
    repaired, repairs = repair_glitches(clip)
    assert repairs == [] and repaired is clip


def test_a_flip_is_blended_between_the_good_frames(tmp_path):
    clip = walk(tmp_path)
    sl = clip.skeleton.dof_slices
    j = next(i for i in range(1, len(sl)) if sl[i].stop - sl[i].start == 3)  # a ball joint
    dofs = clip.skeleton.dof_slices[j]
    broken_angles = clip.motion.angles.copy()
    broken_angles[100:106, dofs.start] += np.pi  # a 180 degree flip for 6 frames (50 ms)
    broken = with_angles(clip, broken_angles)
    repaired, repairs = repair_glitches(broken)
    assert [(r.joint, r.start, r.stop) for r in repairs] == [(clip.skeleton.joints[j].name, 100, 106)]
    assert repairs[0].peak_deg_s > 10_000
    # The blend runs straight from frame 99 to frame 106 of the original (a slow walk: close to it).
    a, b = clip.motion.angles[99, dofs], clip.motion.angles[106, dofs]
    w = (np.arange(100, 106) - 99) / 7
    np.testing.assert_allclose(repaired.motion.angles[100:106, dofs], a + w[:, None] * (b - a), atol=1e-12)
    np.testing.assert_allclose(repaired.motion.angles[100:106, dofs], clip.motion.angles[100:106, dofs], atol=0.05)
    others = np.ones(clip.motion.angles.shape[1], bool)
    others[dofs] = False
    assert np.array_equal(repaired.motion.angles[:, others], broken.motion.angles[:, others])
    assert np.array_equal(repaired.motion.translations, broken.motion.translations)
    assert np.array_equal(broken.motion.angles, broken_angles), "the input clip is not changed"


def test_a_jump_longer_than_the_gap_is_real_motion(tmp_path):
    clip = walk(tmp_path)
    dofs = clip.skeleton.dof_slices[1]
    angles = clip.motion.angles.copy()
    angles[100:, dofs.start] += 1.0  # a sudden lasting change: not a glitch we can undo
    clip2 = with_angles(clip, angles)
    _, repairs = repair_glitches(clip2, RepairConfig(max_gap_s=0.1))
    assert all(r.stop - r.start <= 12 for r in repairs)
    repaired, _ = repair_glitches(clip2, RepairConfig(max_gap_s=0.1))
    np.testing.assert_array_equal(repaired.motion.angles[150:, dofs], angles[150:, dofs])


def test_cmu_05_06_femur_flips_are_repaired():
    clip = load(mocap("cmu/amc/05_06.amc"), asf=mocap("cmu/asf/08.asf"))
    femur = clip.skeleton.names.index("rfemur")
    assert local_steps_deg_s(clip)[:, femur].max() > 20_000  # the raw file flips the right thigh
    repaired, repairs = repair_glitches(clip)
    spans = [(r.start, r.stop) for r in repairs if r.joint == "rfemur"]
    assert spans == [(121, 128), (146, 156), (165, 175), (192, 201), (432, 441), (459, 466)]
    assert local_steps_deg_s(repaired)[:, femur].max() < 2500
    off, _ = repair_glitches(clip, RepairConfig(enabled=False))
    assert off is clip


def test_repair_settings_in_the_job_config():
    job = resolve({"clip": "x.amc", "repair": {"max_joint_speed_deg_s": 2500}})
    assert job.repair == RepairConfig(max_joint_speed_deg_s=2500.0)
    assert job.to_dict()["repair"] == {"enabled": True, "max_joint_speed_deg_s": 2500.0, "max_gap_s": 0.25}
    with pytest.raises(ConfigError, match="repair: unknown setting"):
        resolve({"clip": "x.amc", "repair": {"speed": 1}})
    with pytest.raises(ConfigError, match="positive"):
        resolve({"clip": "x.amc", "repair": {"max_gap_s": 0}})
