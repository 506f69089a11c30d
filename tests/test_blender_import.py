"""Import operators (bpy, each check in its own process): evaluated bone heads match core's
joint positions within 1 mm; scene fps and range follow the clip; bad files change nothing."""
import csv

import pytest

from blender.runner import run_script
from conftest import MOCAP, mocap

TOL_MM = 1.0


def _check_import(tmp_path, path, asf="", frames=300):
    out = run_script("check_import.py", path, asf, frames, user_dir=tmp_path)
    assert out["bones"] == out["joints"]
    assert out["max_err_mm"] < TOL_MM, out
    assert out["added"] == {"objects": 1, "armatures": 1, "actions": 1}
    assert abs(out["fps"] - out["clip_fps"]) < 1e-3
    assert (out["frame_start"], out["frame_end"]) == (1, out["clip_frames"])
    assert out["keys"] == [out["clip_frames"]], "every F-Curve keys every frame"
    return out


def test_amc_cmu_ballet(tmp_path):
    out = _check_import(tmp_path, mocap("cmu/amc/05_06.amc"), mocap("cmu/asf/08.asf"))
    assert out["clip_fps"] == 120 and out["frames_checked"] == 300
    assert out["fcurves"] == 31 * 4 + 3, "a quaternion per bone, location on the root only"


def test_bvh_cmu(tmp_path):
    _check_import(tmp_path, mocap("cmu/bvh/01_01.bvh"))


def test_bvh_six_channel_joints(tmp_path):
    """Bandai: every joint has 6 channels (location curves on every bone), bones along +X."""
    out = _check_import(tmp_path, mocap("bandai/dataset-1/dataset-1_walk_normal_001.bvh"))
    assert out["fcurves"] == out["bones"] * 7


def test_bvh_ntsc_rate(tmp_path):
    """23.976 fps becomes Blender's 24 / 1.001."""
    out = _check_import(tmp_path, mocap("robust/pybvh/full_precision_frame_time.bvh"))
    assert abs(out["fps"] - 23.976) < 1e-3


# Whole-file problems have no line to point at.
_NO_LINE = {"empty.bvh", "asf_missing_hierarchy.asf"}


def test_bad_files_report_and_change_nothing(tmp_path):
    mocap("malformed/EXPECTED.tsv")
    with open(MOCAP / "malformed" / "EXPECTED.tsv", newline="") as fh:
        expected = {row["file"]: row["expected"] for row in csv.DictReader(fh, delimiter="\t")}
    paths = [MOCAP / "malformed" / name for name in sorted(expected)]
    out = run_script("check_bad_files.py", mocap("cmu/asf/12.asf"), *paths, user_dir=tmp_path)
    assert len(out["files"]) == len(paths)
    for res in out["files"]:
        name = res["path"].rsplit("/", 1)[-1]
        if expected[name] == "parse":
            assert res["ret"] == ["FINISHED"], res
            continue
        assert res["ret"] == ["CANCELLED"], res
        assert res["added"] == {"objects": 0, "armatures": 0, "actions": 0}, res
        assert name in res["message"], res
        if name not in _NO_LINE:
            assert ", line " in res["message"], res
