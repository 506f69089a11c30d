"""`python -m core train-kinematic` (SIGTERM, resume numbering) and `forecast-eval` (table, --json)."""
import json
import signal
import subprocess
import sys
import time

from conftest import ROOT
from kinematic_fixtures import TINY_NETS, clip_paths


def core(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "core", *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


def progress(job):
    path = job / "progress.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def test_sigterm_resume_then_forecast_eval(tmp_path):
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps({"erd": TINY_NETS["erd"], "steps_per_iteration": 2}))
    job = tmp_path / "erd"
    cmd = [sys.executable, "-m", "core", "train-kinematic", "--clips", *clip_paths(), "--model", "erd",
           "--config", cfg, "--iterations", 100000, "--job-dir", job]
    proc = subprocess.Popen(list(map(str, cmd)), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while len(progress(job)) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    status = json.loads((job / "status.json").read_text())
    assert status["state"] == "cancelled"
    n = len(progress(job))
    assert n >= 2 and status["iteration"] == n
    assert json.loads((job / "config.json").read_text())["model"] == "erd"
    assert isinstance(json.loads((job / "repairs.json").read_text()), dict)  # {clip: [repairs]}, these have none
    proc = core("train-kinematic", "--job-dir", job, "--resume", "--iterations", n + 2)
    assert proc.returncode == 0, proc.stderr
    recs = progress(job)
    assert [r["iteration"] for r in recs] == list(range(1, n + 3))
    assert recs[-1]["windows"] == (n + 2) * 2 * 16
    assert json.loads((job / "status.json").read_text())["state"] == "done"

    proc = core("forecast-eval", job, "--samples", 3)
    assert proc.returncode == 0, proc.stderr
    assert "MAE" in proc.stdout and "FAE" in proc.stdout and "Zero-velocity" in proc.stdout and "ERD" in proc.stdout
    assert "split: 2 train / 2 test clips" in proc.stdout
    proc = core("forecast-eval", job, "--json")
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert [r["method"] for r in res["rows"]] == ["ERD", "Zero-velocity"]
    for r in res["rows"]:
        assert {"method", "physics_based", "mae", "fae", "samples"} <= set(r) and r["mae"] > 0
    assert {"past", "future", "fps", "windows", "split", "data", "eval_clip_names"} <= set(res["info"])
    assert res["info"]["future"] == 60 and res["info"]["past"] == 30

    proc = core("train-kinematic", "--job-dir", tmp_path / "x", "--clips", tmp_path / "none*.bvh", "--iterations", 1)
    assert proc.returncode == 1 and "no such file" in proc.stderr
