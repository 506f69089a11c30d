"""Import operators (bpy, each check in its own process): evaluated bone heads match core's
joint positions within 1 mm; scene fps and range follow the clip; bad files change nothing."""
import csv
import json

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
_NO_LINE = {"empty.bvh", "asf_missing_hierarchy.asf", "05_06.amc"}


def test_bad_files_report_and_change_nothing(tmp_path):
    mocap("malformed/EXPECTED.tsv")
    with open(MOCAP / "malformed" / "EXPECTED.tsv", newline="") as fh:
        expected = {row["file"]: row["expected"] for row in csv.DictReader(fh, delimiter="\t")}
    asf = str(mocap("cmu/asf/12.asf"))
    amc_ok = str(MOCAP / "malformed" / "ok_16_15_first20.amc")
    spec = [[str(MOCAP / "malformed" / name), amc_ok if name.endswith(".asf") else asf] for name in sorted(expected)]
    # an AMC whose skeleton is not given and cannot be found (no cmu/asf/05.asf)
    spec.append([str(mocap("cmu/amc/05_06.amc")), ""])
    expected["05_06.amc"] = "error"
    out = run_script("check_bad_files.py", json.dumps(spec), user_dir=tmp_path)
    assert len(out["files"]) == len(spec)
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
    assert "skeleton" in out["files"][-1]["message"]


def test_amc_finds_its_asf(tmp_path):
    """No ASF given: 01_01.amc finds ../asf/01.asf (core.mocap.find_asf)."""
    out = run_script("check_import.py", mocap("cmu/amc/01_01.amc"), "", 60, user_dir=tmp_path)
    assert out["max_err_mm"] < TOL_MM and out["bones"] == 31


def test_operators_have_undo_and_menu_entries(tmp_path):
    out = run_script("check_import.py", mocap("malformed/ok_base_20frames.bvh"), "", 5, user_dir=tmp_path)
    assert out["undo"] == {"rfc.import_bvh": True, "rfc.import_amc": True}
    assert out["file_import_menu"] and out["sidebar_panel"] == "RFC"
