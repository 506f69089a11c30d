"""core.mocap.clipset: a set of clips' qpos and the source clip in one .npz; round trip, and
every kind of damage is one MocapFormatError naming the file and the problem."""
import numpy as np
import pytest

from core.errors import MocapFormatError
from core.mocap import load, save_clip
from core.mocap.clipset import ClipSet, load_clipset, save_clipset
from conftest import ROOT

DEMO = ROOT / "examples" / "05_06.amc"


@pytest.fixture(scope="module")
def clipset():
    clip = load(DEMO, asf=ROOT / "examples" / "08.asf")  # the demo clip of the repository
    rng = np.random.default_rng(0)
    return ClipSet(["a.bvh", "b.bvh"], [rng.normal(size=(5, 9)), rng.normal(size=(3, 9))], 30.0, True, False,
                   clip, "two made-up clips")


def arrays_of(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def test_round_trip(tmp_path, clipset):
    path = save_clipset(clipset, tmp_path / "clips.npz")
    back = load_clipset(path)
    assert back.names == clipset.names and (back.fps, back.repair, back.align) == (30.0, True, False)
    assert all(np.array_equal(x, y) for x, y in zip(back.qpos, clipset.qpos))
    assert np.array_equal(back.clip.motion.angles, clipset.clip.motion.angles)
    assert [j.name for j in back.clip.skeleton.joints] == [j.name for j in clipset.clip.skeleton.joints]
    assert back.note == "two made-up clips"
    assert [p.name for p in tmp_path.iterdir()] == ["clips.npz"], "no temp file left behind"


def damage(kind, arrays):
    if kind == "nan":
        arrays["qpos"][2, 4] = np.nan
    elif kind == "frames":
        arrays["frames"] = arrays["frames"] + 1
    elif kind == "names":
        arrays["names"] = np.array(["a.bvh", "a.bvh"])
    elif kind == "source":
        arrays["clip.angles"] = arrays["clip.angles"][:, :3]
    elif kind == "format":
        arrays["format"] = np.array("rfc-clip")
    return arrays


@pytest.mark.parametrize("kind, problem", [
    ("nan", "non-finite qpos values"),
    ("frames", "sum to qpos' 8 rows"),
    ("names", "two clips have the same name"),
    ("source", "angles must be (frames,"),
    ("format", "unsupported clip set format 'rfc-clip'"),
])
def test_inconsistent_arrays_are_named(tmp_path, clipset, kind, problem):
    path = save_clipset(clipset, tmp_path / "clips.npz")
    np.savez(path, **damage(kind, arrays_of(path)))
    with pytest.raises(MocapFormatError) as e:
        load_clipset(path)
    assert str(e.value).startswith(f"{path}: ") and problem in str(e.value), str(e.value)


def test_unreadable_and_wrong_files_are_named(tmp_path, clipset):
    path = save_clipset(clipset, tmp_path / "clips.npz")
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 3])
    with pytest.raises(MocapFormatError, match="not a readable .npz clip set"):
        load_clipset(path)
    path.write_text("names,qpos\n")
    with pytest.raises(MocapFormatError, match="not a readable .npz clip set"):
        load_clipset(path)
    save_clip(clipset.clip, path)  # a single clip's file is not a clip set
    with pytest.raises(MocapFormatError, match="not an RFC clip set: missing names, frames, qpos"):
        load_clipset(path)
    with pytest.raises(MocapFormatError, match="no such file"):
        load_clipset(tmp_path / "nothing.npz")
