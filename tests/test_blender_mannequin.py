"""The mannequin (bpy, own process): the humanoid's shapes as bone-parented meshes that move
exactly like the MuJoCo bodies."""
from blender.runner import run_script


def test_mannequin_follows_the_humanoid_bodies(tmp_path):
    out = run_script("check_mannequin.py", tmp_path, user_dir=tmp_path)
    assert out["shapes"] == out["bodies"] and out["names_match"] and out["added"] == 1 + out["shapes"]
    assert out["parent_types"] == ["BONE"] and out["verts"] > 100
    assert out["err"] < 1e-5, out
