"""Dataset: clip-disjoint deterministic split, windows, normalization, one skeleton."""
import numpy as np
import pytest

from conftest import mocap
from core.kinematic.dataset import (STILL_STD, DataConfig, DatasetError, Normalizer, Windows, load_clips, motion_kind,
                                    split_clips)
from kinematic_fixtures import BANDAI, clip_paths


@pytest.fixture(scope="module")
def data():
    return load_clips(clip_paths())


def test_split_deterministic_disjoint_per_kind():
    names = [f"dataset-2_run_normal_{i:03d}.bvh" for i in range(1, 11)] + \
            [f"dataset-2_walk_normal_{i:03d}.bvh" for i in range(1, 6)]
    cfg = DataConfig(test_fraction=0.2)
    train, test = split_clips(names, cfg)
    assert (train, test) == split_clips(names, cfg)
    assert not set(train) & set(test) and sorted(train + test) == list(range(len(names)))
    kinds = [motion_kind(names[i]) for i in test]
    assert kinds.count("dataset-2_run_normal") == 2 and kinds.count("dataset-2_walk_normal") == 1
    explicit = split_clips(names, DataConfig(test_clips=("dataset-2_walk_normal_003.bvh",)))
    assert [names[i] for i in explicit[1]] == ["dataset-2_walk_normal_003.bvh"]
    with pytest.raises(DatasetError):
        split_clips(names, DataConfig(test_clips=("nope.bvh",)))


def test_windows_and_normalizer(data):
    train, test = split_clips(data.names, DataConfig())
    assert len(test) == 2 and {motion_kind(data.names[i]) for i in test} == {
        "dataset-2_walk_normal", "dataset-2_walk-turn-right_normal"}
    w = Windows.from_clips(data, train, 30, 60, stride=1)
    assert len(w) == sum(data.feats[i].shape[0] - 89 for i in train)
    assert set(w.clip) == set(train)
    k = len(w) - 1
    np.testing.assert_array_equal(w.gather([k])[0], data.feats[w.clip[k]][w.offset[k]:w.offset[k] + 90])
    w3 = Windows.from_clips(data, train, 30, 60, stride=3)
    assert np.all(np.diff(w3.offset[w3.clip == w3.clip[0]]) == 3)
    norm = Normalizer.fit(data.feats[i] for i in train)
    z = norm.encode(np.concatenate([data.feats[i] for i in train]))
    assert np.abs(z.mean(0)).max() < 1e-3
    frames = np.concatenate([data.feats[i] for i in train])
    moving = norm.std >= STILL_STD
    np.testing.assert_allclose(norm.decode(z)[:, moving], frames[:, moving], atol=1e-4)
    # features still in the data come back as their mean, within a few of their tiny stds
    assert np.abs(norm.decode(z)[:, ~moving] - frames[:, ~moving]).max() < 5 * STILL_STD


def test_features_still_in_the_data_encode_to_their_mean():
    """A hinge the data never moves must not turn a simulated wobble into a huge input."""
    rng = np.random.default_rng(0)
    frames = rng.normal(size=(500, 4)).astype(np.float32)
    frames[:, 2] = 0.25  # still in every training frame
    frames[:, 3] = 0.5 + 0.002 * rng.normal(size=500)  # all but still (0.1 degree)
    norm = Normalizer.fit([frames])
    wobbling = frames[:3].copy()
    wobbling[:, 2:] += 0.03  # the simulated humanoid moves them a little
    z = norm.encode(wobbling)
    np.testing.assert_array_equal(z[:, 2:], 0.0)
    np.testing.assert_allclose(z[:, :2], (wobbling[:, :2] - norm.mean[:2]) / norm.std[:2], rtol=1e-6)
    # a saved model (its mean and std only) encodes the same after loading
    again = Normalizer(norm.mean.copy(), norm.std.copy())
    np.testing.assert_array_equal(again.encode(wobbling), z)


def test_short_clip_skipped(data):
    w = Windows.from_clips(data, [0, 1], 30, 240)  # 270 frames needed: clip 1 (265) is too short
    assert w.skipped == [data.names[1]] and len(w) == 273 - 269
    with pytest.raises(DatasetError):
        Windows.from_clips(data, [1], 30, 240)


def test_other_skeleton_refused():
    cmu = mocap("cmu/amc/05_06.amc")
    with pytest.raises(DatasetError, match="skeleton"):
        load_clips([clip_paths()[0], str(cmu)], asf=str(mocap("cmu/asf/08.asf")))


def test_clip_glitches_are_repaired_before_training_unless_turned_off():
    """CMU 05_06's right-femur flips (core.mocap.repair) are blended over in a dataset too."""
    paths = [str(mocap("cmu/amc/05_06.amc"))]
    asf = str(mocap("cmu/asf/08.asf"))
    fixed, raw = load_clips(paths, asf=asf), load_clips(paths, asf=asf, repair=False)
    assert raw.repairs == {}
    assert "rfemur" in {r.joint for r in fixed.repairs["05_06.amc"]}
    # Frames where a hinge jumps over 2 rad in 1/30 s (3400 deg/s): the flips, and only them.
    # The feet are left out: in frames 30-45 the file's right foot itself turns up to 90
    # degrees per 1/30 s while turned over, and rolled back (core.mocap.foot_roll) its three
    # hinges still jump there.
    model = fixed.humanoid.model
    feet = [model.jnt_qposadr[j] - 7 for j in range(model.njnt) if "foot" in model.joint(j).name]
    legs_arms_spine = np.setdiff1d(np.arange(fixed.qpos[0].shape[1] - 7), feet)
    flips = lambda q: int((np.abs(np.diff(q[:, 7:][:, legs_arms_spine], axis=0)).max(axis=1) > 2.0).sum())  # noqa: E731
    assert flips(raw.qpos[0]) >= 6 and flips(fixed.qpos[0]) == 0
    assert DataConfig().repair is True


def test_clips_align_to_the_humanoid_s_whole_turns_and_ranges():
    """Bandai's UpperLeg_R_Zrotation sits near +-pi: each clip's own conversion puts it at -3.1
    in run_001 and +3.1 in walk-turn-left_022 (2 pi outside the first clip's joint range).
    Aligned, both clips use the range's turn and every frame lies within the ranges."""
    paths = [str(mocap(BANDAI + n)) for n in ("dataset-2_run_normal_001.bvh", "dataset-2_walk-turn-left_normal_022.bvh")]
    raw, aligned = load_clips(paths, align=False), load_clips(paths)
    model = aligned.humanoid.model
    hip = model.jnt_qposadr[model.joint("UpperLeg_R_Zrotation").id]
    raw_means = [q[:, hip].mean() for q in raw.qpos]
    assert abs(raw_means[0] - raw_means[1]) > 5.0  # the same pose, a whole turn apart
    means = [q[:, hip].mean() for q in aligned.qpos]
    assert abs(means[0] - means[1]) < 0.5 and means[0] == pytest.approx(raw_means[0])
    for q, r in zip(aligned.qpos, raw.qpos):
        turns = (q[:, 7:] - r[:, 7:]) / (2 * np.pi)
        np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)  # whole turns only: the same poses
        lo, hi = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
        assert (q[:, 7:] >= lo).all() and (q[:, 7:] <= hi).all()
    outside = lambda d: sum(int(((q[:, 7:] < d.humanoid.model.jnt_range[1:, 0]) |
                                 (q[:, 7:] > d.humanoid.model.jnt_range[1:, 1])).any()) for q in d.qpos)
    assert outside(raw) == 1 and DataConfig().align_hinges is True
