"""The Ray backend on a real local Ray instance (ray.init(num_cpus=2)), started and shut
down by this module: the same results as the local backend, a lost worker replaced, a job
joining a cluster by its address."""
import functools
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import ray
import torch
from ray import cloudpickle

import toy_env
from conftest import ROOT, mocap
from kinematic_fixtures import clip_paths, train_tiny_dual
from core.jobs import Budget, load_checkpoint, read_progress, read_status, run_training
from core.ppo import ppo_config
from core.ray_cluster import init_local
from core.sampling import EnvShards, SamplerConfig
from sampling_checks import humanoid_iterations_match, numbers
from toy_env import TOY_PPO, LosesWorkerOnce, PointMassEnv

CFG = ppo_config("fast", **TOY_PPO)


@pytest.fixture(scope="module", autouse=True)
def cluster():
    cloudpickle.register_pickle_by_value(toy_env)  # the tests' env is not installed on the workers
    init_local(num_cpus=2, object_store_memory=300 * 2**20)
    yield
    ray.shutdown()


def policy_weights(job_dir):
    return torch.load(job_dir / "policy.pt", weights_only=True)["policy"]


def assert_same_policy(a, b, atol=1e-6):
    wa, wb = policy_weights(a), policy_weights(b)
    assert wa.keys() == wb.keys()
    for k in wa:
        torch.testing.assert_close(wa[k], wb[k], atol=atol, rtol=0)


def test_ray_trains_the_toy_task_like_the_local_backend(tmp_path):
    shards = EnvShards(PointMassEnv, num_envs=16)
    for name, backend in (("local", "local"), ("ray", "ray")):
        res = run_training(shards, CFG, Budget(iterations=3), tmp_path / name,
                           sampler=SamplerConfig(backend=backend, workers=2))
        assert (res.state, res.samples) == ("done", 3 * 512)
    assert numbers(tmp_path / "local") == numbers(tmp_path / "ray")  # same code, same streams: bit for bit
    assert_same_policy(tmp_path / "local", tmp_path / "ray")
    # A job moves between backends on resume: from the cluster to this machine and back.
    res = run_training(shards, CFG, Budget(iterations=4), tmp_path / "ray", resume=True,
                       sampler=SamplerConfig(backend="local", workers=2))
    res = run_training(shards, CFG, Budget(iterations=5), tmp_path / "ray", resume=True,
                       sampler=SamplerConfig(backend="ray", workers=2))
    assert (res.iteration, res.samples) == (5, 5 * 512)
    assert [r["iteration"] for r in read_progress(tmp_path / "ray")] == [1, 2, 3, 4, 5]


def test_ray_humanoid_iteration_matches_local(tmp_path):
    humanoid_iterations_match(tmp_path, ("local", "ray"), seed=2)
    assert_same_policy(tmp_path / "local", tmp_path / "ray", atol=1e-5)


def test_a_lost_worker_is_replaced_and_the_iteration_completes(tmp_path):
    marker = tmp_path / "die-once"
    marker.write_text("the first worker to reach step 5 of an iteration dies")
    shards = EnvShards(functools.partial(LosesWorkerOnce, str(marker), 40), num_envs=16)
    res = run_training(shards, CFG, Budget(iterations=3), tmp_path / "job", sampler=SamplerConfig(backend="ray", workers=2))
    assert not marker.exists(), "no worker died: the test did not test anything"
    assert (res.state, res.iteration, res.samples) == ("done", 3, 3 * 512)
    recs = read_progress(tmp_path / "job")
    assert [r["samples"] for r in recs] == [512, 1024, 1536]
    assert sum(r["worker_restarts"] for r in recs) == 1
    assert recs[1]["worker_restarts"] == 1  # step 40 of a 32-step iteration: in the second one
    assert read_status(tmp_path / "job")["state"] == "done"


def test_a_worker_lost_too_often_fails_the_job_with_a_clear_error(tmp_path):
    class AlwaysDies(PointMassEnv):
        def step(self, actions):
            import os
            os._exit(1)

    shards = EnvShards(AlwaysDies, num_envs=4)
    with pytest.raises(RuntimeError, match="lost 2 times in one iteration"):
        run_training(shards, CFG, Budget(iterations=2), tmp_path,
                     sampler=SamplerConfig(backend="ray", workers=1, max_worker_restarts=1))
    assert read_status(tmp_path)["state"] == "failed"


def test_cli_job_joins_the_cluster_by_its_address(tmp_path):
    address = ray.get_runtime_context().gcs_address
    config = {"clip": str(mocap("cmu/amc/05_06.amc")), "asf": str(mocap("cmu/asf/08.asf")),
              "env": {"num_envs": 4}, "ppo": {"samples_per_iter": 128},
              "sampler": {"backend": "ray", "workers": 2}}
    (tmp_path / "job.json").write_text(json.dumps(config))
    out = subprocess.run([sys.executable, "-m", "core", "train", str(tmp_path / "job.json"), "--iterations", "1",
                          "--ray-address", address, "--job-dir", str(tmp_path / "job")],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    saved = json.loads((tmp_path / "job" / "config.json").read_text())
    assert saved["sampler"] == {"backend": "ray", "workers": 2, "address": address, "cpus_per_worker": 1,
                                "max_worker_restarts": 3, "overlap": True}
    assert [r["samples"] for r in read_progress(tmp_path / "job")] == [128]
    assert np.isfinite(read_progress(tmp_path / "job")[0]["imitation_return"])


@pytest.fixture(scope="module")
def dual_job(tmp_path_factory):
    return train_tiny_dual(tmp_path_factory.mktemp("dual"))


def test_dual_policy_training_on_ray_matches_local(dual_job, tmp_path):
    from core.jobs.files import read_json
    from core.synthesis.job import build_dual, dual_env_shards, resolve_dual

    job = resolve_dual(dict(read_json(dual_job / "config.json"), ppo={"samples_per_iter": 64}), saved=True)
    problem = build_dual(job)
    for backend in ("local", "ray"):
        run_training(dual_env_shards(job, problem), job.ppo, Budget(iterations=1), tmp_path / backend,
                     job_config=job.identity(), sampler=SamplerConfig(backend=backend, workers=2))
    local, remote = numbers(tmp_path / "local"), numbers(tmp_path / "ray")
    assert local[0]["samples"] == remote[0]["samples"] == 64
    for key in ("reward_mean", "policy_loss", "value_loss"):
        assert local[0][key] == pytest.approx(remote[0][key], rel=1e-5, abs=1e-7), key
    assert_same_policy(tmp_path / "local", tmp_path / "ray", atol=1e-5)


def test_crowd_synthesis_as_ray_tasks(dual_job, tmp_path):
    from core.synthesis.synthesize import synthesize

    address = ray.get_runtime_context().gcs_address
    seeds, outs = [7, 8, 9], [tmp_path / f"s{k}.npz" for k in (7, 8, 9)]
    proc = subprocess.run([sys.executable, "-m", "rfc_blender.synth_many", str(dual_job), "--seconds", "2",
                           "--seeds", *map(str, seeds), "--outs", *map(str, outs), "--ray-address", address],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    reports = [json.loads(s.split(" ", 1)[1]) for s in proc.stdout.splitlines() if s.startswith("RFC_SYNTH ")]
    assert sorted(r["seed"] for r in reports) == seeds and all(r["frames"] == 61 for r in reports)
    here = synthesize(dual_job, 2.0, 8)
    with np.load(outs[1]) as z:
        np.testing.assert_allclose(z["qpos"], here["qpos"], atol=1e-9)  # a Ray task plays the same motion
    with np.load(outs[0]) as a, np.load(outs[2]) as b:
        assert not np.allclose(a["qpos"], b["qpos"])


def test_batch_bake_crowd_spreads_characters_over_the_cluster(dual_job, tmp_path):
    from blender.runner import BPY_PYTHON, TRAIN_PYTHON

    address = ray.get_runtime_context().gcs_address
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path), PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([BPY_PYTHON, str(ROOT / "rfc_blender" / "batch.py"), "import", clip_paths()[0], "+",
                           "bake-crowd", "--job-dir", str(dual_job), "--count", "3", "--seconds", "2",
                           "--ray-address", address, "--python", TRAIN_PYTHON,
                           "+", "save", str(tmp_path / "crowd.blend")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    lines = [s for s in proc.stdout.splitlines() if s.startswith("[rfc]")]
    assert any(f"Ray tasks on {address}" in s for s in lines), lines
    assert any("baked 3/3" in s for s in lines), lines
    summary = json.loads(next(s for s in lines if s.startswith("[rfc] crowd {")).split("crowd ", 1)[1])
    assert summary["characters"] == 3 and summary["ray_address"] == address and not summary["errors"]
    assert (tmp_path / "crowd.blend").exists()


def test_batch_train_runs_its_environments_on_the_cluster(tmp_path):
    from blender.runner import BPY_PYTHON, TRAIN_PYTHON

    address = ray.get_runtime_context().gcs_address
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path), PYTHONDONTWRITEBYTECODE="1")
    job = tmp_path / "job"
    proc = subprocess.run([BPY_PYTHON, str(ROOT / "rfc_blender" / "batch.py"), "import",
                           str(mocap("cmu/amc/05_06.amc")), "--asf", str(mocap("cmu/asf/08.asf")), "+", "train",
                           "--iterations", "1", "--tiny", "--job-dir", str(job), "--ray-address", address,
                           "--ray-workers", "2", "--python", TRAIN_PYTHON], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    saved = json.loads((job / "config.json").read_text())
    assert saved["sampler"]["backend"] == "ray" and saved["sampler"]["workers"] == 2
    assert saved["sampler"]["address"] == address
    assert read_status(job)["state"] == "done" and len(read_progress(job)) == 1
    assert len(load_checkpoint(job)[2]["workers"]) == 2
