"""core.mocap.clipfile: the .npz clip the add-on exports round-trips exactly; bad files are MocapFormatError."""
import numpy as np
import pytest

from core.errors import MocapFormatError
from core.mocap import load, save_clip
from core.mocap.synthetic import write_walk_bvh


def test_npz_round_trip_is_exact(tmp_path):
    clip = load(write_walk_bvh(tmp_path / "walk.bvh", frames=40))
    clip.skeleton.joints[3].limits = np.array([[-1.0, 1.0], [-0.5, 0.5], [-2.0, 2.0]])
    out = load(save_clip(clip, tmp_path / "walk.npz"))
    assert out.skeleton.names == clip.skeleton.names and out.fps == clip.fps
    np.testing.assert_array_equal(out.motion.angles, clip.motion.angles)
    np.testing.assert_array_equal(out.joint_positions(), clip.joint_positions())
    np.testing.assert_array_equal(out.end_site_positions(), clip.end_site_positions())
    assert [j.has_translation for j in out.skeleton.joints] == [j.has_translation for j in clip.skeleton.joints]
    assert [j.dof_names for j in out.skeleton.joints] == [j.dof_names for j in clip.skeleton.joints]
    np.testing.assert_array_equal(out.skeleton.joints[3].limits, clip.skeleton.joints[3].limits)
    assert out.skeleton.joints[2].limits is None


def test_bad_npz_files(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(MocapFormatError, match="junk.npz"):
        load(junk)
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(MocapFormatError, match="not an RFC clip"):
        load(other)
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, format=np.array([{"x": 1}], dtype=object))
    with pytest.raises(MocapFormatError):
        load(pickled)
