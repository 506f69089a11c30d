"""Export (bpy, own process): armature + action + frame range -> core Clip whose joint
positions match the source within 1 mm: the add-on's armatures, Blender's own BVH import,
and a hand-keyed rig on a moving, scaled object."""
from blender.runner import run_script
from conftest import mocap


def test_export_round_trips(tmp_path):
    out = run_script("check_export.py", mocap("bandai/dataset-1/dataset-1_walk_normal_001.bvh"),
                     mocap("cmu/amc/05_06.amc"), mocap("cmu/asf/08.asf"), user_dir=tmp_path)
    assert out["bvh_err_mm"] < 1.0 and out["amc_err_mm"] < 1.0 and out["native_err_mm"] < 1.0, out
    assert out["bvh_frames"] == 120 and out["bvh_fps"] == 30 and out["amc_frames"] == 60
    assert out["bvh_translating"] == ["joint_Root", "Hips"], "translation only where the pose moves it"
    assert out["bvh_dofs"] == 3 * 22
    assert out["amc_action_restored"] and out["frame_current"] == 1
    assert out["native_rotation_mode"] != "QUATERNION", "Blender's importer keys Euler bones"
    assert out["hand_err_mm"] < 1.0 and out["hand_translating"] == ["hip"], out
