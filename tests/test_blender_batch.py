"""rfc_blender/batch.py with the bpy module (own process): import -> train -> bake -> preview ->
save in one call, the saved .blend holds the baked action and arrows; --help; errors exit 1."""
import os
import subprocess

from blender.runner import BPY_PYTHON, ROOT, TRAIN_PYTHON, run_script

from core.mocap.synthetic import write_walk_bvh

BATCH = ROOT / "rfc_blender" / "batch.py"


def batch(tmp_path, *args, timeout=240):
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path), PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([BPY_PYTHON, str(BATCH), *map(str, args)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_batch_end_to_end(tmp_path):
    bvh = write_walk_bvh(tmp_path / "walk.bvh", frames=60)
    job, out, blend = tmp_path / "job", tmp_path / "pngs", tmp_path / "demo.blend"
    proc = batch(tmp_path, "import", bvh, "+", "train", "--iterations", 2, "--tiny", "--job-dir", job,
                 "--python", TRAIN_PYTHON, "--mode", "explicit",
                 "+", "bake", "+", "preview", "--frames", 2, "--size", "96x128", "--out", out, "+", "save", blend,
                 "+", "report")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    lines = [s for s in proc.stdout.splitlines() if s.startswith("[rfc]")]
    assert any("iteration 2" in s for s in lines), lines
    assert any("baked job onto 'walk_RFC'" in s for s in lines) and any("mpjpe_mm" in s for s in lines)
    assert any(": eval at " in s and "MPJPE" in s for s in lines), "a line per evaluation while it trains"
    report = [s for s in lines if s.startswith(("[rfc] result:", "[rfc] MPJPE:", "[rfc] residual force:"))]
    assert len(report) == 3 and "(the best policy, iteration" in report[0], lines
    assert lines[-2:] == [f"[rfc] see {out / 'filmstrip.png'}", f"[rfc] see {out / 'learning_curve.png'}"]
    for name in ("filmstrip.png", "learning_curve.png"):
        data = (out / name).read_bytes()
        assert data.startswith(b"\x89PNG"), name
    w = int.from_bytes((out / "filmstrip.png").read_bytes()[16:20], "big")
    assert w == 2 * 96, "two tiles side by side"
    assert (job / "result.npz").exists() and blend.exists()
    saved = run_script("check_saved.py", blend, user_dir=tmp_path)
    assert saved["baked"] == ["walk_RFC"] and "walk_RFC_job" in saved["actions"]
    assert saved["force_collections"] == ["RFC Forces job"] and saved["mannequins"] >= 2 * 16
    assert saved["arrows"] == 3, "explicit mode: one arrow per body (the pelvis and both feet by default)"


def test_batch_help_and_errors(tmp_path):
    proc = batch(tmp_path, "--help")
    assert proc.returncode == 0
    for word in ("import", "train", "bake", "preview", "save", "demo", "--minutes", "blender -b"):
        assert word in proc.stdout, word
    assert "--tiny" not in proc.stdout and "--iterations" not in proc.stdout, "test-only options stay hidden"
    proc = batch(tmp_path, "import", tmp_path / "missing.bvh")
    assert proc.returncode == 1 and "missing.bvh" in proc.stderr and "Traceback" not in proc.stderr
    proc = batch(tmp_path, "bake")
    assert proc.returncode == 1 and "train" in proc.stderr
    proc = batch(tmp_path, "frobnicate")
    assert proc.returncode == 2
