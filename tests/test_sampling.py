"""Sampling workers and the local backend (no Ray needed): shards, merging, normalizer sync."""
import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from core.config_util import ConfigError
from core.jobs import Budget, load_checkpoint, read_progress, run_training
from core.ppo import PPO, Collector, RunningNormalizer, ppo_config
from core.ppo.rollout import Rollout
from core.sampling import EnvShards, SamplerConfig, make_sampler, merge_rollouts
from core.training import resolve
from conftest import mocap
from toy_env import TOY_PPO, PointMassEnv

CFG = ppo_config("fast", **TOY_PPO)
ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_normalizer_merge_equals_updating_with_the_data():
    rng = np.random.default_rng(0)
    a, b = rng.normal(2, 3, (50, 4)), rng.normal(-1, 0.5, (70, 4))
    one = RunningNormalizer(4)
    one.update(a)
    one.update(b)
    left, right = RunningNormalizer(4), RunningNormalizer(4)
    left.update(a)
    right.update(b)
    left.merge(right)
    assert left.count == 120
    np.testing.assert_allclose(left.mean, np.concatenate([a, b]).mean(0), rtol=1e-12)
    np.testing.assert_allclose(left.var, np.concatenate([a, b]).var(0), rtol=1e-12)
    np.testing.assert_allclose(left.m2, one.m2, rtol=1e-12)


def test_shard_sizes_and_seeds():
    shards = EnvShards(PointMassEnv, num_envs=32, seed=5)
    assert shards.sizes(3) == [11, 11, 10]
    envs = [shards.build(k, 3) for k in range(3)]
    assert [e.num_envs for e in envs] == [11, 11, 10]
    starts = [e.reset()[0] for e in envs]
    assert not np.allclose(starts[0], starts[1])  # each shard its own episodes
    assert np.array_equal(shards.build(0, 1).reset(), PointMassEnv(num_envs=32, seed=5).reset())
    with pytest.raises(ValueError, match="more than env.num_envs"):
        shards.sizes(33)


def test_one_local_worker_samples_like_the_learner_itself():
    """Worker 0 uses the learner's own random streams: the same data as Collector(env, ppo)."""
    env = PointMassEnv()
    ppo = PPO(env.obs_dim, env.act_dim, CFG)
    col = Collector(env, ppo)
    col.reset(seed=CFG.seed)
    direct = [col.collect(32) for _ in range(2)]

    sampler = make_sampler(SamplerConfig(), EnvShards(PointMassEnv, num_envs=16), CFG)
    learner = PPO(sampler.obs_dim, sampler.act_dim, CFG)
    sampler.reset(seed=CFG.seed)
    via = [sampler.collect(learner, 32) for _ in range(2)]
    for r1, r2 in zip(direct, via):
        np.testing.assert_array_equal(r1.actions, r2.actions)
        np.testing.assert_allclose(r1.obs, r2.obs, atol=1e-6)
        np.testing.assert_allclose(r1.rewards, r2.rewards)
    np.testing.assert_allclose(learner.normalizer.mean, ppo.normalizer.mean, rtol=1e-12)
    np.testing.assert_allclose(learner.normalizer.m2, ppo.normalizer.m2, rtol=1e-10)


def _rollout(T, n, reward, episodes, ret):
    z = np.zeros((T, n))
    stats = {"reward_mean": reward, "terms": {"a": reward}, "residual_force_mean": 2 * reward, "unstable": 1,
             "episodes": episodes, "return": ret, "imitation_return": ret, "episode_len": ret}
    return Rollout(obs=np.zeros((T, n, 3), np.float32), actions=np.zeros((T, n, 2), np.float32), logp=z, values=z,
                   rewards=z + reward, dones=z.astype(bool), truncated=z.astype(bool), terminal_values=z,
                   last_values=np.full(n, reward), stats=stats)


def test_merge_rollouts_weights_means_by_samples_and_episodes():
    merged = merge_rollouts([_rollout(4, 1, 1.0, 1, 10.0), _rollout(4, 3, 2.0, 3, 20.0)])
    assert merged.obs.shape == (4, 4, 3) and merged.num_samples == 16
    assert merged.last_values.tolist() == [1.0, 2.0, 2.0, 2.0]
    s = merged.stats
    assert s["reward_mean"] == pytest.approx((4 * 1 + 12 * 2) / 16) == pytest.approx(merged.rewards.mean())
    assert s["terms"]["a"] == pytest.approx(1.75) and s["residual_force_mean"] == pytest.approx(3.5)
    assert (s["episodes"], s["unstable"]) == (4, 2)
    assert s["return"] == pytest.approx((10 + 3 * 20) / 4)
    none = merge_rollouts([_rollout(2, 1, 1.0, 0, None), _rollout(2, 1, 1.0, 0, None)])
    assert none.stats["return"] is None and none.stats["episodes"] == 0


def test_local_workers_train_resume_and_keep_their_streams(tmp_path):
    shards = EnvShards(PointMassEnv, num_envs=16)
    two = SamplerConfig(workers=2)
    res = run_training(shards, CFG, Budget(iterations=3), tmp_path / "a", sampler=two)
    assert (res.state, res.samples) == ("done", 3 * 512)
    meta, _, env_state = load_checkpoint(tmp_path / "a")
    assert meta["num_envs"] == 16 and len(env_state["workers"]) == 2
    assert all(r["worker_restarts"] == 0 for r in read_progress(tmp_path / "a"))
    # Same seed and worker count: the same numbers; another worker count: other data.
    run_training(shards, CFG, Budget(iterations=3), tmp_path / "b", sampler=two)
    run_training(shards, CFG, Budget(iterations=3), tmp_path / "c", sampler=SamplerConfig(workers=4))
    ret = {k: [r["return"] for r in read_progress(tmp_path / k)] for k in "abc"}
    assert ret["a"] == ret["b"] != ret["c"]
    # A resume continues with two workers; a checkpoint of two cannot feed one.
    res = run_training(shards, CFG, Budget(iterations=5), tmp_path / "a", resume=True, sampler=two)
    assert res.iteration == 5
    with pytest.raises(ValueError, match="2 sampling workers"):
        run_training(shards, CFG, Budget(iterations=6), tmp_path / "a", resume=True)


def test_several_workers_need_a_shard_recipe(tmp_path):
    with pytest.raises(ValueError, match="EnvShards"):
        run_training(PointMassEnv, CFG, Budget(iterations=1), tmp_path, sampler=SamplerConfig(workers=2))


def test_sampler_config_is_checked_and_where_it_runs_may_change_on_resume():
    with pytest.raises(ConfigError, match="sampler.backend"):
        resolve({"clip": "x.bvh", "sampler": {"backend": "slurm"}})
    with pytest.raises(ConfigError, match="sampler: unknown setting"):
        resolve({"clip": "x.bvh", "sampler": {"nodes": 3}})
    with pytest.raises(ConfigError, match="workers"):
        resolve({"clip": "x.bvh", "sampler": {"workers": 0}})
    one_thread = {"clip": "x.bvh", "env": {"num_threads": 1}}
    local = resolve(one_thread)
    ray = resolve(dict(one_thread, sampler={"backend": "ray", "address": "auto"}))
    assert local.sampler == SamplerConfig(overlap=True) and local.identity() == ray.identity()
    assert local.identity() != resolve(dict(one_thread, sampler={"workers": 2})).identity()
    # Two threads, no section: two worker processes, the same shards as two workers anywhere.
    two = resolve({"clip": "x.bvh"})
    assert two.identity() == resolve(dict(one_thread, sampler={"backend": "ray", "workers": 2})).identity()


def test_local_backend_needs_no_ray_and_ray_backend_says_how_to_install(tmp_path):
    """With `import ray` failing: local training works, the ray backend names the extra."""
    script = f"""
import sys
sys.modules["ray"] = None  # import ray -> ImportError, as on a machine without the extra
sys.path[:0] = [{str(ROOT)!r}, {str(ROOT / 'tests')!r}]
from toy_env import PointMassEnv, TOY_PPO
from core.jobs import Budget, run_training
from core.ppo import ppo_config
from core.sampling import EnvShards, SamplerConfig
shards = EnvShards(PointMassEnv, num_envs=16)
print(run_training(shards, ppo_config("fast", **TOY_PPO), Budget(iterations=1), sys.argv[1] + "/l").state)
try:
    run_training(shards, ppo_config("fast", **TOY_PPO), Budget(iterations=1), sys.argv[1] + "/r",
                 sampler=SamplerConfig(backend="ray"))
except ValueError as e:  # ConfigError
    print("ERROR", e)
"""
    out = subprocess.run([sys.executable, "-c", script, str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert lines[0] == "done"
    assert lines[1].startswith("ERROR") and "requirements-ray.txt" in lines[1]
    assert json.load(open(tmp_path / "r" / "status.json"))["state"] == "failed"


def test_humanoid_pickles_for_remote_workers():
    import pickle

    from core.training import build_problem, env_shards

    job = resolve({"clip": str(mocap("cmu/amc/05_06.amc")), "asf": str(mocap("cmu/asf/08.asf")),
                   "env": {"num_envs": 4, "num_threads": 1}})
    clip, hum, ref = build_problem(job)
    shards = pickle.loads(pickle.dumps(env_shards(job, hum, ref)))
    a, b = shards.build(1, 2), env_shards(job, hum, ref).build(1, 2)
    assert a.num_envs == 2 and a.obs_dim == b.obs_dim
    oa, ob = a.reset(seed=3), b.reset(seed=3)
    act = np.full((2, a.act_dim), 0.1)
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0])


def test_an_unreachable_ray_cluster_is_a_clear_error_not_a_hang(tmp_path):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = subprocess.run([sys.executable, "-m", "core", "train", "--clip", str(mocap("cmu/amc/05_06.amc")),
                          "--asf", str(mocap("cmu/asf/08.asf")), "--iterations", "1", "--backend", "ray",
                          "--ray-address", f"127.0.0.1:{port}", "--job-dir", str(tmp_path / "job")],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 1 and "Traceback" not in out.stderr, out.stderr[-2000:]
    assert f"cannot reach the Ray cluster at '127.0.0.1:{port}'" in out.stderr and "ray start --head" in out.stderr
    assert json.load(open(tmp_path / "job" / "status.json"))["state"] == "failed"
