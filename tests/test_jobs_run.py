"""run_training in-process on the toy env: outputs, checkpoints, failures, resume rules."""
import json
import shutil

import numpy as np
import pytest
import torch

from core.config_util import ConfigError
from core.jobs import Budget, load_checkpoint, load_policy, read_progress, read_status, run_training
from core.jobs.checkpoint import save_checkpoint
from core.jobs.run import _load_warm_start
from core.ppo.trainer import adapt_rate
from core.ppo import PPO, Collector, ppo_config
from toy_env import TOY_PPO, PointMassEnv

CFG = ppo_config("fast", **TOY_PPO)
TIMING = {"wall_s", "time", "steps_per_s", "eta_s", "rollout_s", "update_s"}


def numbers(job_dir):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in read_progress(job_dir)]


def test_job_outputs_and_reproducibility(tmp_path):
    res = run_training(PointMassEnv, CFG, Budget(iterations=4), tmp_path / "a")
    assert (res.state, res.iteration, res.samples) == ("done", 4, 4 * 512)
    status = read_status(tmp_path / "a")
    assert status["state"] == "done" and status["error"] is None and status["iteration"] == 4
    recs = read_progress(tmp_path / "a")
    assert [r["iteration"] for r in recs] == [1, 2, 3, 4]
    assert [r["samples"] for r in recs] == [512, 1024, 1536, 2048]
    for key in ("imitation_return", "episode_len", "residual_force_mean", "steps_per_s", "eta_s", "wall_s"):
        assert isinstance(recs[-1][key], float), key
    assert set(recs[-1]["terms"]) == {"reach", "effort"} and recs[-1]["eta_s"] == 0.0
    assert recs[0]["imitation_return"] != recs[0]["return"]  # the residual-like term is excluded
    meta = json.loads((tmp_path / "a" / "policy.json").read_text())
    assert (meta["obs_dim"], meta["act_dim"], meta["iteration"]) == (4, 2, 4)
    pol = load_policy(tmp_path / "a")
    assert pol(np.zeros((3, 4))).shape == (3, 2) and pol(np.zeros(4)).shape == (2,)

    run_training(PointMassEnv, CFG, Budget(iterations=4), tmp_path / "b")
    assert numbers(tmp_path / "a") == numbers(tmp_path / "b")
    run_training(PointMassEnv, ppo_config("fast", **{**TOY_PPO, "seed": 1}), Budget(iterations=4), tmp_path / "c")
    assert numbers(tmp_path / "a") != numbers(tmp_path / "c")


def test_checkpoint_round_trip(tmp_path):
    env = PointMassEnv()
    ppo = PPO(env.obs_dim, env.act_dim, CFG)
    col = Collector(env, ppo)
    col.reset(seed=0)
    ppo.update(col.collect(32))  # optimizer moments and normalizer statistics are non-trivial
    save_checkpoint(tmp_path, ppo, env, {"iteration": 1})
    meta, state, env_state = load_checkpoint(tmp_path)  # weights_only=True inside
    other = PPO(env.obs_dim, env.act_dim, ppo_config("fast", **{**TOY_PPO, "seed": 99}))
    other.load_state_dict(state)
    env2 = PointMassEnv(seed=5)
    env2.load_state_dict(env_state)
    assert meta == {"iteration": 1} and env2.rng.random() == env.rng.random()
    # Same state -> the same next update, bit for bit (weights, Adam moments, RNG streams).
    rollout = col.collect(32)
    a, b = ppo.update(rollout), other.update(rollout)
    assert a == b
    for x, y in zip(ppo.policy.parameters(), other.policy.parameters()):
        assert torch.equal(x, y)
    # (collect() folded the 2nd batch into ppo's normalizer only, so compare on normalized obs)
    obs = torch.from_numpy(rollout.obs[0])
    assert torch.equal(ppo.policy(obs), other.policy(obs))


def test_resume_continues_numbering_and_counts_minutes_across_resumes(tmp_path):
    run_training(PointMassEnv, CFG, Budget(iterations=2), tmp_path)
    meta, _, _ = load_checkpoint(tmp_path)
    assert (meta["iteration"], meta["samples"]) == (2, 1024) and meta["elapsed_s"] > 0
    res = run_training(PointMassEnv, CFG, Budget(iterations=4), tmp_path, resume=True)
    assert res.iteration == 4
    recs = read_progress(tmp_path)
    assert [r["iteration"] for r in recs] == [1, 2, 3, 4] and recs[-1]["samples"] == 2048
    assert recs[2]["wall_s"] > recs[1]["wall_s"]
    # A minutes budget already spent by earlier sessions: resume is done at once.
    spent_min = recs[-1]["wall_s"] / 60
    res = run_training(PointMassEnv, CFG, Budget(minutes=spent_min * 0.9), tmp_path, resume=True)
    assert (res.state, res.iteration) == ("done", 4) and len(read_progress(tmp_path)) == 4


def test_resume_refuses_changed_settings_and_fresh_start_refuses_a_used_dir(tmp_path):
    run_training(PointMassEnv, CFG, Budget(iterations=1), tmp_path, job_config={"clip": "05_06"})
    with pytest.raises(FileExistsError):
        run_training(PointMassEnv, CFG, Budget(iterations=2), tmp_path)
    changed = ppo_config("fast", **{**TOY_PPO, "gamma": 0.9})
    with pytest.raises(ConfigError, match="ppo.gamma"):
        run_training(PointMassEnv, changed, Budget(iterations=2), tmp_path, resume=True, job_config={"clip": "05_06"})
    assert read_status(tmp_path)["state"] == "done"  # a refused resume leaves the job as it was
    with pytest.raises(ConfigError, match="job.clip"):
        run_training(PointMassEnv, CFG, Budget(iterations=2), tmp_path, resume=True, job_config={"clip": "x"})
    # thread count is not a learning setting
    more_threads = ppo_config("fast", **{**TOY_PPO, "num_threads": 2})
    run_training(PointMassEnv, more_threads, Budget(iterations=2), tmp_path, resume=True, job_config={"clip": "05_06"})
    assert read_status(tmp_path)["state"] == "done"
    torch.set_num_threads(1)


def test_resume_accepts_a_setting_added_since_the_checkpoint(tmp_path):
    run_training(PointMassEnv, CFG, Budget(iterations=1), tmp_path, job_config={"env": {"clip": "05_06"}})
    # A newer code version knows one more setting; the job's loader gave it the job's value.
    newer = {"env": {"clip": "05_06", "heading_axis": "x"}}
    res = run_training(PointMassEnv, CFG, Budget(iterations=2), tmp_path, resume=True, job_config=newer)
    assert res.iteration == 2 and load_checkpoint(tmp_path)[0]["fingerprint"]["job"] == newer
    # Once the checkpoint has it, changing it is a difference again.
    with pytest.raises(ConfigError, match="job.env.heading_axis"):
        run_training(PointMassEnv, CFG, Budget(iterations=3), tmp_path, resume=True,
                     job_config={"env": {"clip": "05_06", "heading_axis": "auto"}})


class WiderPointMass(PointMassEnv):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.dim = 3
        self.obs_dim, self.act_dim = 6, 3
        self.pos, self.target = np.zeros((self.num_envs, 3)), np.zeros((self.num_envs, 3))


def test_warm_start_takes_the_networks_of_another_job_and_numbers_from_one(tmp_path):
    run_training(PointMassEnv, CFG, Budget(iterations=3), tmp_path / "first")
    lower_lr = ppo_config("fast", **{**TOY_PPO, "policy_lr": CFG.policy_lr / 2})
    res = run_training(PointMassEnv, lower_lr, Budget(iterations=1), tmp_path / "next", init_from=tmp_path / "first")
    assert (res.iteration, res.samples) == (1, 512)
    meta, state, _ = load_checkpoint(tmp_path / "next")
    assert meta["init_from"] == {"job_dir": str(tmp_path / "first"), "policy": "last", "iteration": 3, "samples": 1536}
    # One iteration from the first job's networks, not from a fresh start: the warm job's
    # first update starts where the first job ended (its normalizer counts its samples too).
    _, first_state, _ = load_checkpoint(tmp_path / "first")
    assert state["normalizer"]["count"] > first_state["normalizer"]["count"]
    fresh = run_training(PointMassEnv, lower_lr, Budget(iterations=1), tmp_path / "fresh")
    _, fresh_state, _ = load_checkpoint(tmp_path / "fresh")
    assert state["normalizer"]["count"] > fresh_state["normalizer"]["count"] and fresh.iteration == 1
    assert state["opt_policy"]["param_groups"][0]["lr"] == CFG.policy_lr / 2  # a fresh optimizer, this config's rate
    # A resume of the warm job keeps its origin; a job of other sizes is refused.
    run_training(PointMassEnv, lower_lr, Budget(iterations=2), tmp_path / "next", resume=True, init_from=tmp_path / "x")
    assert load_checkpoint(tmp_path / "next")[0]["init_from"]["iteration"] == 3
    with pytest.raises(ConfigError, match="observations"):
        run_training(WiderPointMass, CFG, Budget(iterations=1), tmp_path / "other", init_from=tmp_path / "first")
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        run_training(PointMassEnv, CFG, Budget(iterations=1), tmp_path / "none", init_from=tmp_path / "missing")


def test_warm_start_from_the_best_policy_takes_its_weights_and_the_checkpoints_value_net(tmp_path):
    run_training(PointMassEnv, CFG, Budget(iterations=1), tmp_path / "early")
    run_training(PointMassEnv, CFG, Budget(iterations=3), tmp_path / "first")
    with pytest.raises(FileNotFoundError, match="best.pt"):
        run_training(PointMassEnv, CFG, Budget(iterations=1), tmp_path / "x", init_from=tmp_path / "first", init_policy="best")
    shutil.copyfile(tmp_path / "early" / "policy.pt", tmp_path / "first" / "best.pt")  # its best: iteration 1
    meta, state = _load_warm_start(tmp_path / "first", "best")
    _, early, _ = load_checkpoint(tmp_path / "early")
    _, first, _ = load_checkpoint(tmp_path / "first")
    assert (meta["iteration"], meta["samples"]) == (1, 512)
    assert all(torch.equal(tensor, early["policy"][name]) for name, tensor in state["policy"].items())
    assert not all(torch.equal(tensor, first["policy"][name]) for name, tensor in state["policy"].items())
    for name, tensor in state["value"].items():
        assert torch.equal(tensor, first["value"][name])
    assert state["normalizer"]["count"] == early["normalizer"]["count"] < first["normalizer"]["count"]
    run_training(PointMassEnv, CFG, Budget(iterations=1), tmp_path / "next", init_from=tmp_path / "first", init_policy="best")
    assert load_checkpoint(tmp_path / "next")[0]["init_from"] == {
        "job_dir": str(tmp_path / "first"), "policy": "best", "iteration": 1, "samples": 512}
    with pytest.raises(ValueError, match="init_policy"):
        run_training(PointMassEnv, CFG, Budget(iterations=1), tmp_path / "y", init_from=tmp_path / "first", init_policy="top")


def test_target_kl_adapts_the_policy_rate_and_a_resume_keeps_it(tmp_path):
    assert adapt_rate(1e-4, 0.05, 0.01, 1e-4) == pytest.approx(1e-4 / 1.5)  # KL above 2x target: slower
    assert adapt_rate(1e-5, 0.001, 0.01, 1e-4) == pytest.approx(1.5e-5)      # below half: faster
    assert adapt_rate(1e-5, 0.01, 0.01, 1e-4) == 1e-5                       # in the band: unchanged
    assert adapt_rate(1e-4, 0.001, 0.01, 1e-4) == 1e-4                      # never above the configured rate
    assert adapt_rate(1.2e-6, 1.0, 0.01, 1e-4) == pytest.approx(1e-6)       # nor below 1 % of it
    tiny = ppo_config("fast", **{**TOY_PPO, "target_kl": 1e-9})  # every update is "too far"
    run_training(PointMassEnv, tiny, Budget(iterations=2), tmp_path)
    run_training(PointMassEnv, tiny, Budget(iterations=3), tmp_path, resume=True)
    rates = [r["policy_lr"] for r in read_progress(tmp_path)]
    assert rates == pytest.approx([TOY_PPO["policy_lr"] / 1.5 ** k for k in (1, 2, 3)])
    plain = run_training(PointMassEnv, CFG, Budget(iterations=2), tmp_path / "plain")
    assert plain.iteration == 2 and {r["policy_lr"] for r in read_progress(tmp_path / "plain")} == {TOY_PPO["policy_lr"]}
    with pytest.raises(ConfigError, match="target_kl"):
        ppo_config("fast", target_kl=0)


class Exploding(PointMassEnv):
    def step(self, actions):
        self.calls = getattr(self, "calls", 0) + 1
        if self.calls > 40:
            raise FloatingPointError("simulation exploded")
        return super().step(actions)


def test_exception_marks_failed_and_reraises(tmp_path):
    with pytest.raises(FloatingPointError):
        run_training(Exploding, CFG, Budget(iterations=5), tmp_path)
    status = read_status(tmp_path)
    assert status["state"] == "failed"
    assert status["error"] == "FloatingPointError: simulation exploded"
    assert "Traceback" in status["traceback"]
    assert [r["iteration"] for r in read_progress(tmp_path)] == [1]
    assert load_checkpoint(tmp_path)[0]["iteration"] == 1


def test_status_transitions_keep_created_at(tmp_path):
    from core.jobs import write_status
    queued = write_status(tmp_path, "queued")
    assert queued["state"] == "queued" and queued["error"] is None
    run_training(PointMassEnv, CFG, Budget(samples=600), tmp_path)  # overshoots to whole iterations
    status = read_status(tmp_path)
    assert status["created_at"] == queued["created_at"] and status["finished_at"] >= status["started_at"]
    assert (status["state"], status["samples"]) == ("done", 1024)
    with pytest.raises(ValueError):
        write_status(tmp_path, "paused")


def test_stop_inside_an_iteration_keeps_policy_equal_to_checkpoint(tmp_path):
    from core.jobs import StopFlag
    flag = StopFlag()

    class StopsMidway(PointMassEnv):
        def step(self, actions):
            self.calls = getattr(self, "calls", 0) + 1
            if self.calls == 32 * 2 + 5:  # inside the 3rd iteration's collection
                flag.set()
            return super().step(actions)

    res = run_training(StopsMidway, CFG, Budget(iterations=10), tmp_path, stop_flag=flag)
    assert (res.state, res.iteration) == ("cancelled", 2)
    _, state, _ = load_checkpoint(tmp_path)
    pol = torch.load(tmp_path / "policy.pt", weights_only=True)
    assert pol["normalizer"]["count"] == state["normalizer"]["count"] == 2 * 512
    for k, v in state["policy"].items():
        assert torch.equal(pol["policy"][k], v)
    # an update can be abandoned too (between minibatches)
    env = PointMassEnv()
    ppo = PPO(env.obs_dim, env.act_dim, CFG)
    col = Collector(env, ppo)
    assert ppo.update(col.collect(32), should_stop=lambda: True) is None


def test_a_policy_that_does_not_fit_the_environment_is_refused(tmp_path):
    run_training(PointMassEnv, CFG, Budget(iterations=1), tmp_path)
    policy = load_policy(tmp_path)
    assert policy.check_fits(PointMassEnv(), "job") is policy
    wider = PointMassEnv()
    wider.obs_dim += 8  # e.g. a state that has grown since the job was trained
    with pytest.raises(ConfigError, match="job: the policy was trained with observations of size 4 .* has 12"):
        policy.check_fits(wider, "job")
