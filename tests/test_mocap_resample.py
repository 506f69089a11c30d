"""Resampling to the policy rate, and angle unwrapping along time."""
import numpy as np
import pytest

from core.mocap import load
from core.mocap.synthetic import walk_bvh_text
from mocap_fixtures import TINY_BVH, load_shared


def _walk(tmp_path, frames=121, fps=120.0, **kw):
    path = tmp_path / "walk.bvh"
    path.write_text(walk_bvh_text(frames, fps, **kw))
    return load(path)


def test_integer_ratio_picks_every_nth_frame(tmp_path):
    clip = _walk(tmp_path)
    low = clip.resample(30)
    assert low.fps == 30 and low.frames == 31
    assert np.array_equal(low.motion.angles, clip.motion.angles[::4])
    assert np.array_equal(low.motion.translations, clip.motion.translations[::4])
    assert np.array_equal(low.joint_positions(), clip.joint_positions()[::4])


def test_real_clip_120_to_30(tmp_path):
    clip = load_shared("cmu/amc/05_06.amc", "cmu/asf/08.asf")
    low = clip.resample(30)
    assert low.frames == (clip.frames - 1) // 4 + 1
    assert np.array_equal(low.motion.angles, clip.motion.angles[::4])


def _lerp_reference(values, src_fps, fps, n):
    """Plain loop: value at time k / fps by linear interpolation between the two neighbours."""
    out = []
    for k in range(n):
        x = k * src_fps / fps
        i = min(int(np.floor(x + 1e-9)), len(values) - 1)
        j = min(i + 1, len(values) - 1)
        w = x - i if j > i else 0.0
        out.append(values[i] * (1 - w) + values[j] * w)
    return np.array(out)


@pytest.mark.parametrize("fps", [50.0, 29.97, 37.0, 200.0])
def test_other_ratios_interpolate(tmp_path, fps):
    clip = _walk(tmp_path)
    out = clip.resample(fps)
    ref = _lerp_reference(clip.motion.angles, clip.fps, fps, out.frames)
    np.testing.assert_allclose(out.motion.angles, ref, atol=1e-12)
    ref_t = _lerp_reference(clip.motion.translations, clip.fps, fps, out.frames)
    np.testing.assert_allclose(out.motion.translations, ref_t, atol=1e-12)


@pytest.mark.parametrize("src,dst,frames", [(120, 30, 121), (120, 30, 885), (120, 50, 100), (30, 120, 17),
                                            (23.976, 30, 50), (37.037, 30, 82)])
def test_duration_is_preserved(tmp_path, src, dst, frames):
    """The last sample lies within one output frame of the clip's end, never after it."""
    clip = _walk(tmp_path, frames=frames, fps=src)
    out = clip.resample(dst)
    last_src = (clip.frames - 1) / clip.fps
    last_dst = (out.frames - 1) / out.fps
    assert last_src - 1 / dst < last_dst <= last_src + 1e-9
    assert abs(out.duration_s - clip.duration_s) < 1 / dst + 1 / src


def test_same_rate_is_identity_and_bad_rate_is_refused(tmp_path):
    clip = _walk(tmp_path)
    same = clip.resample(clip.fps)
    assert np.array_equal(same.motion.angles, clip.motion.angles)
    for bad in (0, -30):
        with pytest.raises(ValueError):
            clip.resample(bad)


def test_single_frame_clip(tmp_path):
    clip = _walk(tmp_path, frames=1)
    assert clip.resample(30).frames == 1


# ---- unwrapping -----------------------------------------------------------------------------

def _spin_bvh(degrees):
    """TINY_BVH with the root's Yrotation (and the spine's, reversed) set per frame."""
    head = TINY_BVH.split("Frames:")[0]
    rows = []
    for d in degrees:
        row = [0.0, 95.0, 0.0, 0.0, 0.0, d] + [0.0, 0.0, -d] + [0.0] * 9
        rows.append(" ".join(f"{v:.3f}" for v in row))
    return head + f"Frames: {len(rows)}\nFrame Time: 0.0333333\n" + "\n".join(rows) + "\n"


def test_angles_across_180_are_unwrapped(tmp_path):
    wrapped = [170, 175, 179, -179, -175, -170, -179.5, 179.5]
    path = tmp_path / "spin.bvh"
    path.write_text(_spin_bvh(wrapped))
    clip = load(path)
    root_yaw = np.rad2deg(clip.motion.angles[:, 2])
    spine_yaw = np.rad2deg(clip.motion.angles[:, 5])
    np.testing.assert_allclose(root_yaw, [170, 175, 179, 181, 185, 190, 180.5, 179.5], atol=1e-9)
    np.testing.assert_allclose(spine_yaw, -root_yaw, atol=1e-9)
    assert np.abs(np.diff(clip.motion.angles, axis=0)).max() < np.deg2rad(11)
    # Unwrapping changes the numbers, not the poses.
    wrapped_clip = clip.frame_range(0, clip.frames)
    wrapped_clip.motion.angles = np.angle(np.exp(1j * clip.motion.angles))
    np.testing.assert_allclose(wrapped_clip.joint_positions(), clip.joint_positions(), atol=1e-9)


def test_turning_walk_has_no_jumps(tmp_path):
    """A walk that turns 3 times around (written wrapped, as files are) unwraps to a steady yaw."""
    clip = _walk(tmp_path, frames=400, fps=40.0, turn_deg_s=108.0)
    yaw = clip.motion.angles[:, clip.skeleton.dof_slices[0]][:, 2]
    assert np.ptp(yaw) > 5 * np.pi
    steps = np.diff(yaw)
    np.testing.assert_allclose(steps, steps[0], atol=1e-6)
    assert np.abs(np.diff(clip.motion.angles, axis=0)).max() < 0.2
    resampled = clip.resample(30)
    assert np.abs(np.diff(resampled.motion.angles, axis=0)).max() < 0.25


def test_amc_angles_are_unwrapped_too(tmp_path):
    from mocap_fixtures import TINY_ASF

    lines = [":FULLY-SPECIFIED", ":DEGREES"]
    for f, d in enumerate([178, -178, -174], 1):
        lines += [str(f), f"root 0 13.5 0 0 {d} 0", "lfemur 0 0 0", "ltibia 0", "rfemur 0 0 0", "rtibia 0", "spine 0 0 0"]
    (tmp_path / "t.asf").write_text(TINY_ASF)
    (tmp_path / "t.amc").write_text("\n".join(lines) + "\n")
    clip = load(tmp_path / "t.amc", asf=tmp_path / "t.asf")
    root = clip.skeleton.dof_slices[0]
    ry = np.rad2deg(clip.motion.angles[:, root])
    assert np.abs(np.diff(ry, axis=0)).max() < 5
