"""The extension frame: Blender's validator accepts the manifest, the zip ships only the
add-on, its engine and its bundled synthesizer, and the installed zip works inside Blender
(bpy, own process), the bundled synthesizer without training."""
import tomllib
import zipfile

import pytest

from blender.runner import ROOT, extension_cli, run_script
from conftest import mocap


@pytest.fixture(scope="module")
def built_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    proc = extension_cli("build", "--source-dir", ROOT, "--output-dir", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    zips = list(out.glob("*.zip"))
    assert len(zips) == 1, proc.stdout
    return zips[0]


def test_manifest_passes_blenders_validator():
    proc = extension_cli("validate", ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success" in proc.stdout
    with open(ROOT / "blender_manifest.toml", "rb") as fh:
        manifest = tomllib.load(fh)
    assert manifest["id"] == "rfc_blender" and manifest["schema_version"] == "1.0.0"
    assert manifest["blender_version_min"] == "4.2.0"
    assert set(manifest["permissions"]) == {"files", "network"}


def test_zip_ships_addon_and_engine_only(built_zip):
    with zipfile.ZipFile(built_zip) as zf:
        names = zf.namelist()
    top = {n.split("/")[0] for n in names}
    assert top == {"blender_manifest.toml", "__init__.py", "rfc_blender", "core", "models"}, sorted(top)
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
    assert "rfc_blender/anim_compat.py" in names and "core/mocap/__init__.py" in names
    shipped = {n for n in names if n.startswith("models/")}
    for n in ("kinematic/model.pt", "control/policy.pt", "control/config.json", "clips.npz", "README.md"):
        assert f"models/cmu_locomotion/{n}" in shipped, n
    assert not [n for n in names if n.lower().endswith((".bvh", ".amc", ".asf"))], "no mocap files ship"
    assert not [n for n in shipped if "checkpoint" in n], "resume state stays in the repository"
    assert not [n for n in shipped if n.startswith("models/candidates/")], "synthesizers in training stay out"
    proc = extension_cli("validate", built_zip)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_installed_zip_enables_and_imports(built_zip, tmp_path):
    user = tmp_path / "blender_user"
    user.mkdir()
    bvh = mocap("robust/bvh_python/test_mocapbank.bvh")
    out = run_script("check_install.py", built_zip, bvh, user_dir=user)
    assert out["enabled"] and out["ret"] == ["FINISHED"]
    installed = str(user / "extensions" / "user_default" / "rfc_blender")
    for key in ("package_file", "op_file", "core_file"):
        assert out[key].startswith(installed), (key, out[key])
    assert out["op_module"].startswith("bl_ext.user_default.rfc_blender.rfc_blender.")
    assert not out["top_level_core"], "the installed add-on must use its bundled core"
    assert out["armature"] == "ARMATURE" and out["bones"] == 19
    assert out["mannequin"] >= 10, "the installed add-on builds the mannequin with its bundled core"
    assert out["added"] == {"objects": 1 + out["mannequin"], "armatures": 1, "actions": 1}
    assert out["import_menu"] and out["disabled_removes_operator"]
    # training and baking from the installed copy
    assert out["prefs_class"] == "RFCPreferences" and out["engine_root"] == installed
    assert out["train"] == ["FINISHED"] and out["job_state"] == "done", out
    assert out["jobs_root"].startswith(str(user / "extensions" / ".user" / "user_default" / "rfc_blender"))
    assert out["job_dir"].startswith(out["jobs_root"])
    assert out["bake"] == ["FINISHED"] and out["baked"]


def test_installed_zip_bakes_a_crowd_from_the_bundled_synthesizer(built_zip, tmp_path):
    """No training: the zip ships models/cmu_locomotion; Bake Crowd in an empty scene imports
    its rig and bakes characters whose bones follow their synthesis results."""
    user = tmp_path / "blender_user"
    user.mkdir()
    out = run_script("check_bundled.py", built_zip, 2, 1.0, user_dir=user, timeout=300)
    installed = str(user / "extensions" / "user_default" / "rfc_blender")
    assert out["synthesizers"] == ["cmu_locomotion"] and out["folder"].startswith(installed)
    assert {"rfc.bake_crowd", "rfc.bake_synth", "rfc.train_synth"} <= set(out["panel_ops"])
    assert "Bundled: cmu_locomotion" in out["panel_labels"] and out["panel_job_dirs"] == [out["folder"]]
    assert out["crowd"] == ["FINISHED"] and out["characters"] == 2 and out["seeds"] == [2000, 2001]
    assert len(out["rigs"]) == 1 and out["rig_mannequin"] >= 10, "the rig is imported with its mannequin"
    assert out["frames"] == 31
    assert out["pos_err_mm"] < 1.0, "each character's bones are where its synthesis put the bodies"
    assert out["results_outside_extension"], "the installed extension folder is only read"
    assert out["synth"] == ["FINISHED"] and out["rigs_after_synth"] == 1, "Bake Synthesis reuses the rig"
    assert len(out["synth_onto"]) == 1, out["synth_onto"]
