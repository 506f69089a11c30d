"""Bake Physics (bpy, own process): a tiny trained job is evaluated on demand, and the baked
action puts every simulated body exactly where result.npz has it (position and orientation,
through a moved, turned and scaled armature object); the residual force gets a keyed arrow."""
from blender.runner import run_script


def test_bake_keys_equal_result_and_arrows_keyed(tmp_path):
    out = run_script("check_bake.py", tmp_path, user_dir=tmp_path, timeout=240)
    assert out["mannequin_source"] == out["mannequin_copy"] == out["bodies"], "the copy gets its own mannequin"
    # the copy, its mannequin and one arrow (implicit: one root force)
    assert out["undo"] and out["objects_added"] == 2 + out["mannequin_copy"]
    assert out["original_action"] == "walkAction", "COPY leaves the source armature alone"
    assert out["fcurves"] == out["bones"] * 7 and out["keys"] == [out["result_frames"]], "every bone, every frame"
    assert out["frames_integral"]
    assert out["pos_err_mm"] < 0.01 and out["rot_err"] < 1e-5, out
    assert out["merged"] == ["LeftToe", "RightToe"]
    assert out["force_collections"] == 1 and out["arrows"] == 1
    assert out["arrow_fcurves"] == ["location", "rotation_quaternion", "scale"]
    assert out["arrow_keys"] == [out["result_frames"]]
    assert out["arrow_loc_err"] < 1e-5 and out["arrow_len_err"] < 1e-5 and out["arrow_dir_err"] < 1e-4
    assert out["first_force"] == 0.0 and out["first_scale"] == [0.0, 0.0, 0.0], "no force: hidden arrow"
    assert out["hidden_after_toggle"] and out["shown_after_toggle"]
    assert out["self_action"].startswith("walk_RFC_")
    assert "mpjpe_mm" in out["metrics"]
