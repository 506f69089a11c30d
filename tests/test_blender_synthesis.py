"""Motion synthesis in Blender (bpy module, own processes, tiny scale, 4 Bandai clips):
batch train-synth (both stages) -> bake-synth (keys = the synthesized result) -> bake-crowd of
3 (own collection, shared mesh data, minimum spacing, placement, different motions) -> save;
and the operators: one job in the list across both stages, cancel and resume, curves, panel."""
import os
import subprocess

import pytest

from blender.runner import BPY_PYTHON, ROOT, TRAIN_PYTHON, run_script
from kinematic_fixtures import clip_paths

BATCH = ROOT / "rfc_blender" / "batch.py"


def batch(tmp_path, *args, timeout=240):
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path), PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([BPY_PYTHON, str(BATCH), *map(str, args)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_batch_train_synth_bake_synth_and_crowd(tmp_path):
    clips = clip_paths()
    job, blend = tmp_path / "synth", tmp_path / "crowd.blend"
    proc = batch(tmp_path, "import", clips[0], "+", "train-synth", "--clips", *clips, "--iterations", 2, "--tiny",
                 "--job-dir", job, "--python", TRAIN_PYTHON, "+", "bake-synth", "--seconds", 3, "--seed", 5,
                 "+", "bake-crowd", "--count", 3, "--seconds", 3, "--layout", "scatter", "--area", "8x8",
                 "--spacing", 2.5, "--seed", 1, "--threads", 2, "+", "save", blend)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    lines = [s for s in proc.stdout.splitlines() if s.startswith("[rfc]")]
    assert any("kinematic iteration 2" in s for s in lines) and any("control iteration 2" in s for s in lines), lines
    assert any("synthesized 3 s (seed 5)" in s for s in lines) and any("baked 3/3" in s for s in lines), lines
    assert any("mean_realtime_factor" in s for s in lines), lines
    assert (job / "kinematic" / "model.pt").exists() and (job / "control" / "policy.pt").exists()
    out = run_script("check_synth_saved.py", blend, job, 5, 3, user_dir=tmp_path)
    assert out["synth_frames"][0] == 91
    assert out["synth_pos_err_mm"] < 1.0, "the baked bones are where the synthesis put its bodies"
    assert len(out["baked"]) == 1 and out["synth_arrows"], "Bake Synthesis adds arrows"
    assert out["crowds"] == ["RFC Crowd dataset-2_walk_normal_001"] and len(out["characters"]) == 3
    assert out["character_collections"] == out["crowds"], "the characters live in the crowd's collection only"
    assert out["rig_meshes"] >= 10 and out["meshes_shared"] and out["armature_data_shared"]
    assert out["mesh_users"] >= 4, "the rig and three characters share each mesh"
    assert out["seeds"] == [1000, 1001, 1002] and len(set(out["actions"])) == 3
    assert out["min_spacing"] >= 2.5
    assert out["start_offset_m"] < 1e-3, "each character starts on its object's place"
    assert out["motion_diff_m"] > 0.01, "different seeds, different motions"


def test_batch_synth_help_and_errors(tmp_path):
    proc = batch(tmp_path, "--help")
    assert proc.returncode == 0
    for word in ("train-synth", "bake-synth", "bake-crowd", "--count", "--layout", "--facing", "--area"):
        assert word in proc.stdout, word
    proc = batch(tmp_path, "train-synth", "--python", TRAIN_PYTHON)
    assert proc.returncode == 1 and "--clips" in proc.stderr and "Traceback" not in proc.stderr
    os.makedirs(tmp_path / "empty")
    proc = batch(tmp_path, "import", clip_paths()[0], "+", "bake-crowd", "--job-dir", tmp_path / "empty", "--count", 2)
    assert proc.returncode == 1 and "no trained control policy" in proc.stderr, proc.stderr[-2000:]


def test_operators_one_job_cancel_resume(tmp_path):
    out = run_script("check_synth_ui.py", tmp_path, *clip_paths()[:3], user_dir=tmp_path, timeout=240)
    assert out["returned_s"] < 5, "Train Motion Synthesizer must not wait for the worker"
    assert out["clips"] == 3 and out["kinds"] == ["synth"]
    assert "stage 1/2" in out["summary_kinematic"] and out["after_cancel"] == "cancelled" and out["can_resume"]
    assert out["curve_kinematic"] and out["curve_control"], "the curve plots the loss, then the imitation return"
    assert out["kinematic_iterations"] == [1, 2, 3, 4] and out["control_iterations"] == [1, 2, 3, 4]
    assert out["final"] == "done" and out["fraction"] == 1.0 and out["rescanned"] == ["synth"]
    assert out["stages_seen"] == ["kinematic", "control"]
    assert {"operator", "prop"} <= set(out["drawn"])
    assert out["bake_synth"] == ["FINISHED"] and out["synth_frames"] == 61
    assert out["crowd"] == ["FINISHED"] and out["crowd_characters"] == 2 and out["crowd_facings_deg"] == [90.0, 90.0]
    assert "two" in out["one_action_error"]
