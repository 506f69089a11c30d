"""Every non-malformed .bvh/.amc of ../shared/mocap loads, with the right rate, axes and units."""
import csv

import numpy as np
import pytest

from conftest import MOCAP
from mocap_fixtures import load_shared

NOT_HUMAN = {
    "robust/jaanga/hand1.bvh": "hand skeleton",
    "robust/jaanga/header-only.bvh": "hand skeleton",
    "robust/jaanga/hello-world.bvh": "hand skeleton (Leap Motion)",
    "robust/fairmotion/sinusoidal.bvh": "4-joint synthetic chain",
    "robust/bvh_anim/test_simple.bvh": "2 joints",
    "robust/pybvh/full_precision_frame_time.bvh": "2 joints",
    "robust/pybvh/rotation_first_root.bvh": "4 joints",
}
Z_UP = {
    "robust/pybvh/bvh_test1.bvh", "robust/pybvh/standard_skeleton.bvh", "robust/makehuman/walk1.bvh",
    "robust/makehuman/tpose.bvh", "robust/makehuman/face-poseunits.bvh",
    # a Y-up rest skeleton that the root rotation stands up along Z in every frame
    "robust/pybvh/bvh_test3.bvh",
}
UNITS = {"bandai/": "cm", "robust/makehuman/": "dm", "cmu/bvh/01_0": "cmu", "cmu/bvh/cmu_12": "cmu"}


def _manifest():
    path = MOCAP / "MANIFEST.tsv"
    if not path.exists():
        return {}
    with open(path) as f:
        return {r["path"]: r for r in csv.DictReader(f, delimiter="\t")}


MANIFEST = _manifest()
FILES = sorted(p for p in MANIFEST if p.endswith((".bvh", ".amc")) and not p.startswith("malformed/"))


def test_the_shared_data_is_all_listed():
    if not MOCAP.is_dir():
        pytest.skip("../shared/mocap is not present")
    on_disk = {str(p.relative_to(MOCAP)) for p in MOCAP.rglob("*") if p.suffix in (".bvh", ".amc")}
    assert {p for p in on_disk if not p.startswith("malformed/")} == set(FILES)
    assert len(FILES) > 150


@pytest.mark.parametrize("rel", FILES or [pytest.param(None, marks=pytest.mark.skip("no shared data"))])
def test_shared_file_loads(rel):
    clip = load_shared(rel)
    row = MANIFEST[rel]
    pos = clip.joint_positions()
    assert pos.shape == (clip.frames, len(clip.skeleton.joints), 3)
    assert np.isfinite(pos).all() and np.isfinite(clip.end_site_positions()).all()
    if row["frames"].isdigit():  # declared count, also where the file has more data rows
        assert clip.frames == int(row["frames"])
    try:
        fps = float(row["fps"])
    except ValueError:
        fps = None
    if fps:
        assert clip.fps == pytest.approx(fps, rel=1e-4)
    assert clip.duration_s == pytest.approx(clip.frames / clip.fps)
    if rel in NOT_HUMAN:
        return
    assert 0.3 < clip.height_m() < 2.5, f"height {clip.height_m():.3f} m"
    if rel.endswith(".bvh"):
        assert clip.up_axis == ("z" if rel in Z_UP else "y")
    for prefix, unit in UNITS.items():
        if rel.startswith(prefix):
            assert clip.units == unit
    if rel.endswith(".amc"):
        assert clip.units == "cmu" and clip.up_axis == "y"


@pytest.mark.parametrize("rel,declared", [("robust/assimp/Boxing_Toes.bvh", 3069), ("robust/jaanga/hello-world.bvh", 82)])
def test_extra_data_rows_are_ignored(rel, declared):
    path = MOCAP / rel
    if not path.exists():
        pytest.skip("no shared data")
    lines = path.read_text().splitlines()
    start = next(i for i, s in enumerate(lines) if s.lower().startswith("frame time")) + 1
    assert sum(1 for s in lines[start:] if s.strip()) == declared + 1  # the file really has one more
    assert load_shared(rel).frames == declared


def test_bandai_root_travel_is_not_height():
    """Bandai's joint_Root stays put while Hips travels metres: still Y up, cm, human height."""
    clip = load_shared("bandai/dataset-2_normal/dataset-2_run_normal_001.bvh")
    assert (clip.up_axis, clip.units) == ("y", "cm")
    travel = np.ptp(clip.joint_positions()[:, 1, :2], axis=0).max()
    assert travel > 3.0 and 1.0 < clip.height_m() < 2.0


def test_makehuman_position_channels_are_displacements():
    """MakeHuman writes zeros in non-root position channels: the bones keep their OFFSETs."""
    clip = load_shared("robust/makehuman/tpose.bvh")
    rest = clip.skeleton.rest_positions()
    posed = clip.joint_positions()[0]
    bones = [i for i, j in enumerate(clip.skeleton.joints) if j.parent >= 0]
    rest_len = np.linalg.norm(rest[bones] - rest[[clip.skeleton.joints[i].parent for i in bones]], axis=1)
    posed_len = np.linalg.norm(posed[bones] - posed[[clip.skeleton.joints[i].parent for i in bones]], axis=1)
    np.testing.assert_allclose(posed_len, rest_len, atol=1e-4)  # the file has a few 0.01 mm displacements
    assert 1.4 < clip.height_m() < 2.0
