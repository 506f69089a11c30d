"""The Ray backend on a real local Ray instance (ray.init(num_cpus=2)), started and shut
down by this module: the same results as the local backend, a lost worker replaced, a job
joining a cluster by its address."""
import functools
import json
import subprocess
import sys

import numpy as np
import pytest
import ray
import torch
from ray import cloudpickle

import toy_env
from conftest import ROOT, mocap
from core.jobs import Budget, read_progress, read_status, run_training
from core.ppo import ppo_config
from core.ray_cluster import runtime_env
from core.sampling import EnvShards, SamplerConfig
from core.training import build_problem, env_shards, resolve
from toy_env import TOY_PPO, LosesWorkerOnce, PointMassEnv

CFG = ppo_config("fast", **TOY_PPO)
TIMING = {"wall_s", "time", "steps_per_s", "eta_s", "rollout_s", "update_s"}


@pytest.fixture(scope="module", autouse=True)
def cluster():
    cloudpickle.register_pickle_by_value(toy_env)  # the tests' env is not installed on the workers
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, object_store_memory=300 * 2**20,
             runtime_env=runtime_env())
    yield
    ray.shutdown()


def numbers(job_dir):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in read_progress(job_dir)]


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


def test_ray_humanoid_iteration_matches_local(tmp_path):
    job = resolve({"clip": str(mocap("cmu/amc/05_06.amc")), "asf": str(mocap("cmu/asf/08.asf")),
                   "env": {"num_envs": 4, "num_threads": 1}, "ppo": {"samples_per_iter": 256}, "seed": 2})
    clip, hum, ref = build_problem(job)
    for backend in ("local", "ray"):
        res = run_training(env_shards(job, hum, ref), job.ppo, Budget(iterations=2), tmp_path / backend,
                           job_config=job.identity(), sampler=SamplerConfig(backend=backend, workers=2))
        assert res.state == "done" and res.samples == 2 * 256
    local, remote = numbers(tmp_path / "local"), numbers(tmp_path / "ray")
    for a, b in zip(local, remote):
        for key in ("reward_mean", "imitation_return", "episode_len", "policy_loss", "value_loss"):
            assert a[key] == pytest.approx(b[key], rel=1e-5, abs=1e-7), key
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
                                "max_worker_restarts": 3}
    assert [r["samples"] for r in read_progress(tmp_path / "job")] == [128]
    assert np.isfinite(read_progress(tmp_path / "job")[0]["imitation_return"])
