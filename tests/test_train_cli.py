"""`python -m core train` and `evaluate` end to end on the real humanoid, at tiny budgets."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import ROOT, mocap

TINY = {"env": {"num_envs": 4, "num_threads": 1},
        "ppo": {"samples_per_iter": 512, "minibatch_size": 256, "epochs": 2, "policy_hidden": [64, 64],
                "value_hidden": [64, 64]}}


def core(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "core", *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


def write_config(tmp_path, **extra):
    cfg = {"clip": str(mocap("cmu/amc/05_06.amc")), "asf": str(mocap("cmu/asf/08.asf")), **TINY, **extra}
    path = tmp_path / "job.json"
    path.write_text(json.dumps(cfg))
    return path


def progress(job):
    return [json.loads(line) for line in (job / "progress.jsonl").read_text().splitlines()]


def test_train_then_evaluate(tmp_path):
    job = tmp_path / "job"
    proc = core("train", write_config(tmp_path), "--job-dir", job, "--iterations", 3, "--mode", "explicit")
    assert proc.returncode == 0, proc.stderr
    recs = progress(job)
    assert [r["iteration"] for r in recs] == [1, 2, 3]
    assert recs[-1]["samples"] == 3 * 512
    for key in ("samples", "wall_s", "imitation_return", "episode_len", "residual_force_mean", "steps_per_s", "eta_s"):
        assert key in recs[-1]
    assert json.loads((job / "status.json").read_text())["state"] == "done"
    for name in ("config.json", "policy.pt", "checkpoint.pt", "reference.npz", "humanoid.xml", "repairs.json"):
        assert (job / name).exists(), name
    repairs = json.loads((job / "repairs.json").read_text())
    assert {"joint": "rfemur", "start": 165, "stop": 175} in [{k: r[k] for k in ("joint", "start", "stop")} for r in repairs]
    assert "repaired 70 glitch(es)" in proc.stdout
    proc = core("evaluate", job, "--json")
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads(proc.stdout.strip().splitlines()[-1])
    for key in ("mpjpe_mm", "success", "fall_frame", "residual_force_mean_n", "residual_force_peak_n",
                "residual_force_body_weight_ratio", "foot_skating_m_s", "ground_penetration_mm"):
        assert key in metrics
    assert metrics["mpjpe_mm"] > 0 and metrics["residual_force_peak_n"] >= metrics["residual_force_mean_n"]
    import numpy as np
    with np.load(job / "result.npz") as z:
        f = z["qpos"].shape[0]
        assert z["body_pos"].shape[:1] == (f,) and z["residual_force"].shape == (f, 3, 3)
        assert z["residual_point"].shape == (f, 3, 3)


def test_bad_configs_fail_clearly_and_write_nothing(tmp_path):
    job = tmp_path / "job"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"clip": str(mocap("cmu/amc/05_06.amc")), "asf": str(mocap("cmu/asf/08.asf")),
                               "env": {"num_envz": 3}}))
    proc = core("train", bad, "--job-dir", job, "--iterations", 1)
    assert proc.returncode != 0 and "num_envz" in proc.stderr and "Traceback" not in proc.stderr
    assert not job.exists()
    proc = core("train", "--clip", mocap("malformed/trunc_mid_frame.bvh"), "--job-dir", job, "--iterations", 1)
    assert proc.returncode != 0 and "trunc_mid_frame.bvh" in proc.stderr and not job.exists()
    proc = core("train", "--clip", mocap("malformed/ok_base_20frames.bvh"), "--job-dir", job, "--iterations", 1)
    assert proc.returncode != 0 and "too short" in proc.stderr and not job.exists()
    proc = core("train", "--clip", tmp_path / "missing.bvh", "--job-dir", job, "--iterations", 1)
    assert proc.returncode != 0 and "missing.bvh" in proc.stderr
    proc = core("train", write_config(tmp_path), "--job-dir", job, "--print-config")
    resolved = json.loads(proc.stdout)
    assert resolved["env"]["residual_mode"] == "implicit" and resolved["ppo"]["samples_per_iter"] == 512


def test_sigterm_then_resume_keeps_counting(tmp_path):
    job = tmp_path / "job"
    cmd = [sys.executable, "-m", "core", "train", str(write_config(tmp_path)), "--job-dir", str(job), "--iterations", "200"]
    worker = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline:
        if (job / "progress.jsonl").exists() and len(progress(job)) >= 2:
            break
        time.sleep(0.3)
    worker.send_signal(signal.SIGTERM)
    assert worker.wait(timeout=120) == 0
    assert json.loads((job / "status.json").read_text())["state"] == "cancelled"
    done_before = len(progress(job))
    proc = core("train", "--job-dir", job, "--resume", "--iterations", done_before + 2)
    assert proc.returncode == 0, proc.stderr
    iters = [r["iteration"] for r in progress(job)]
    assert iters == list(range(1, done_before + 3))
    assert json.loads((job / "status.json").read_text())["state"] == "done"
