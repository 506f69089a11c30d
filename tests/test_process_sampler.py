"""The processes backend (one spawned worker process per shard): the same results as the
local backend, lost workers replaced, errors raised as themselves, no processes left behind."""
import functools
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import ROOT, mocap
from core.config_util import ConfigError
from core.jobs import Budget, read_progress, read_status, run_training
from core.ppo import ppo_config
from core.sampling import EnvShards, SamplerConfig
from core.training import resolve
from sampling_checks import humanoid_iterations_match, numbers
from toy_env import TOY_PPO, AlwaysDies, LosesWorkerOnce, PointMassEnv

CFG = ppo_config("fast", **TOY_PPO)
def test_processes_train_the_toy_task_like_the_local_backend_and_resume_across(tmp_path):
    shards = EnvShards(PointMassEnv, num_envs=16)
    for backend in ("local", "processes"):
        res = run_training(shards, CFG, Budget(iterations=3), tmp_path / backend,
                           sampler=SamplerConfig(backend=backend, workers=2))
        assert (res.state, res.samples) == ("done", 3 * 512)
    assert numbers(tmp_path / "local") == numbers(tmp_path / "processes")  # bit for bit
    res = run_training(shards, CFG, Budget(iterations=4), tmp_path / "processes", resume=True,
                       sampler=SamplerConfig(backend="local", workers=2))
    res = run_training(shards, CFG, Budget(iterations=5), tmp_path / "processes", resume=True,
                       sampler=SamplerConfig(backend="processes", workers=2))
    assert (res.iteration, res.samples) == (5, 5 * 512)
    for iterations in (4, 5):  # the same resumes (a resume starts new episodes), all local
        run_training(shards, CFG, Budget(iterations=iterations), tmp_path / "local", resume=True,
                     sampler=SamplerConfig(backend="local", workers=2))
    assert numbers(tmp_path / "local") == numbers(tmp_path / "processes")


def test_overlapped_collection_learns_alike_on_both_backends_lags_one_update_and_resumes(tmp_path):
    shards = EnvShards(PointMassEnv, num_envs=16)
    for backend in ("local", "processes"):
        res = run_training(shards, CFG, Budget(iterations=3), tmp_path / backend,
                           sampler=SamplerConfig(backend=backend, workers=2, overlap=True))
        assert (res.state, res.samples) == ("done", 3 * 512)
    assert numbers(tmp_path / "local") == numbers(tmp_path / "processes")  # bit for bit
    run_training(shards, CFG, Budget(iterations=3), tmp_path / "plain", sampler=SamplerConfig(backend="local", workers=2))
    lagged, plain = numbers(tmp_path / "local"), numbers(tmp_path / "plain")
    assert lagged[0] == plain[0]  # the first batch comes from the policy it updates
    # The second was collected while the first update ran, so by the first policy again.
    assert lagged[1]["return"] != plain[1]["return"] and lagged[1]["policy_loss"] != plain[1]["policy_loss"]
    res = run_training(shards, CFG, Budget(iterations=5), tmp_path / "processes", resume=True,
                       sampler=SamplerConfig(backend="processes", workers=2, overlap=True))
    assert (res.state, res.iteration, res.samples) == ("done", 5, 5 * 512)
    assert [r["iteration"] for r in read_progress(tmp_path / "processes")] == [1, 2, 3, 4, 5]
    # How a job learns may not change on a resume (its identity), where it runs may.
    base = {"clip": "x.bvh", "env": {"num_threads": 2}}
    assert resolve(dict(base, sampler={"overlap": False})).identity() != resolve(base).identity()
    assert resolve(base).identity() == resolve(dict(base, sampler={"backend": "ray", "workers": 2})).identity()


def test_overlapped_collection_still_learns_the_toy_task(tmp_path):
    res = run_training(EnvShards(PointMassEnv, num_envs=16), CFG, Budget(iterations=35), tmp_path,
                       sampler=SamplerConfig(backend="processes", workers=2, overlap=True))
    returns = [r["return"] for r in read_progress(tmp_path)]
    assert res.state == "done" and np.mean(returns[-5:]) > np.mean(returns[:3]) + 15.0, returns


def test_processes_humanoid_iterations_match_local(tmp_path):
    humanoid_iterations_match(tmp_path, ("local", "processes"), seed=3)


def test_jobs_with_two_or_more_threads_default_to_one_worker_process_per_thread():
    base = {"clip": str(mocap("cmu/amc/05_06.amc")), "asf": str(mocap("cmu/asf/08.asf"))}
    # New jobs overlap collection and updates (NEW_JOB_OVERLAP) on every backend.
    assert resolve(dict(base, env={"num_threads": 2})).sampler == SamplerConfig(backend="processes", workers=2,
                                                                                overlap=True)
    assert resolve(dict(base, env={"num_threads": 1})).sampler == SamplerConfig(overlap=True)
    explicit = {"backend": "local", "workers": 1}
    assert resolve(dict(base, env={"num_threads": 2}, sampler=explicit)).sampler == SamplerConfig(overlap=True)
    # A section that names neither the backend nor the workers keeps the worker per thread.
    plain = resolve(dict(base, env={"num_threads": 2}, sampler={"overlap": False})).sampler
    assert plain == SamplerConfig(backend="processes", workers=2, overlap=False)
    # A job folder's config.json from before the setting: it was not overlapped.
    saved = {"backend": "processes", "workers": 2, "address": None, "cpus_per_worker": 1, "max_worker_restarts": 3}
    assert resolve(dict(base, env={"num_threads": 2}, sampler=saved), saved=True).sampler.overlap is False
    with pytest.raises(ConfigError, match="sampler.overlap: expected true or false"):
        resolve(dict(base, sampler={"overlap": "yes"}))


def test_a_dead_worker_process_is_replaced_and_the_iteration_completes(tmp_path):
    marker = tmp_path / "die-once"
    marker.write_text("the first worker to reach step 40 dies")
    shards = EnvShards(functools.partial(LosesWorkerOnce, str(marker), 40), num_envs=16)
    res = run_training(shards, CFG, Budget(iterations=3), tmp_path / "job",
                       sampler=SamplerConfig(backend="processes", workers=2))
    assert not marker.exists(), "no worker died: the test did not test anything"
    assert (res.state, res.samples) == ("done", 3 * 512)
    recs = read_progress(tmp_path / "job")
    assert [r["worker_restarts"] for r in recs] == [0, 1, 0]


def test_a_worker_process_dying_too_often_fails_the_job_clearly(tmp_path):
    with pytest.raises(RuntimeError, match="lost 2 times in one iteration"):
        run_training(EnvShards(AlwaysDies, num_envs=4), CFG, Budget(iterations=2), tmp_path,
                     sampler=SamplerConfig(backend="processes", workers=1, max_worker_restarts=1))
    assert read_status(tmp_path)["state"] == "failed"


def _bad_env(**kwargs):
    raise ConfigError("env.num_envs: this shard cannot be built")


def test_an_error_in_a_worker_reaches_the_learner_as_itself(tmp_path):
    with pytest.raises(ConfigError, match="this shard cannot be built"):
        run_training(EnvShards(_bad_env, num_envs=4), CFG, Budget(iterations=1), tmp_path,
                     sampler=SamplerConfig(backend="processes", workers=2))


def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(c) for c in f.read().split()]
    except FileNotFoundError:
        return []


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:
        return f.read().split()[2] != "Z"


def _start_cli_job(job_dir):
    # Small iterations (256 samples, one epoch): the test is about processes, not learning.
    config = job_dir.parent / f"{job_dir.name}.json"
    config.write_text(json.dumps({"clip": str(mocap("cmu/amc/05_06.amc")), "asf": str(mocap("cmu/asf/08.asf")),
                                  "ppo": {"samples_per_iter": 256, "minibatch_size": 128, "epochs": 1}}))
    cmd = [sys.executable, "-m", "core", "train", str(config), "--iterations", "50", "--envs", "4", "--threads", "1",
           "--backend", "processes", "--workers", "2", "--job-dir", str(job_dir), "--quiet"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.time() + 120
    while not (job_dir / "progress.jsonl").exists():
        assert proc.poll() is None, proc.stdout.read().decode()
        assert time.time() < deadline, "no iteration within 120 s"
        time.sleep(0.2)
    workers = _children(proc.pid)
    assert len(workers) >= 2, "the job has no worker processes"
    return proc, workers


def _wait_gone(pids, seconds=15):
    deadline = time.time() + seconds
    while any(_alive(p) for p in pids) and time.time() < deadline:
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


def test_cli_job_on_processes_stops_on_sigterm_and_leaves_no_process_after_sigkill(tmp_path):
    proc, workers = _start_cli_job(tmp_path / "term")
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 0
    assert read_status(tmp_path / "term")["state"] == "cancelled"
    assert "Traceback" not in proc.stdout.read().decode(), "a cancel is quiet, workers included"
    assert _wait_gone(workers) == []

    proc, workers = _start_cli_job(tmp_path / "kill")
    proc.kill()
    proc.wait(timeout=30)
    assert _wait_gone(workers) == [], "worker processes outlived their killed job"
    # The killed job resumes (on the processes backend again) from its last checkpoint.
    cmd = [sys.executable, "-m", "core", "train", str(tmp_path / "kill" / "config.json"), "--iterations",
           str(json.loads((tmp_path / "kill" / "checkpoint.json").read_text())["iteration"] + 1),
           "--job-dir", str(tmp_path / "kill"), "--resume", "--quiet"]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert read_status(tmp_path / "kill")["state"] == "done"


def test_blender_training_with_two_cpu_threads_runs_two_worker_processes(tmp_path):
    """The add-on (here its headless batch.py) turns the CPU-threads preference into workers."""
    from blender.runner import BPY_PYTHON, TRAIN_PYTHON
    from core.jobs import load_checkpoint

    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path), PYTHONDONTWRITEBYTECODE="1")
    job = tmp_path / "job"
    proc = subprocess.run([BPY_PYTHON, str(ROOT / "rfc_blender" / "batch.py"), "import",
                           str(mocap("cmu/amc/05_06.amc")), "--asf", str(mocap("cmu/asf/08.asf")), "+", "train",
                           "--iterations", "1", "--tiny", "--threads", "2", "--job-dir", str(job),
                           "--python", TRAIN_PYTHON],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    saved = json.loads((job / "config.json").read_text())
    assert saved["sampler"]["backend"] == "processes" and saved["sampler"]["workers"] == 2
    assert read_status(job)["state"] == "done" and len(read_progress(job)) == 1
    assert len(load_checkpoint(job)[2]["workers"]) == 2
