"""Real PPO on the toy point-mass task: it learns, and it is reproducible."""
import numpy as np
import torch

from core.ppo import PPO, Collector, ppo_config
from toy_env import TOY_PPO, PointMassEnv


def train(iterations, seed=0):
    env = PointMassEnv(seed=seed)
    ppo = PPO(env.obs_dim, env.act_dim, ppo_config("fast", **TOY_PPO, seed=seed))
    col = Collector(env, ppo)
    col.reset(seed=seed)
    history = []
    for _ in range(iterations):
        rollout = col.collect(ppo.rollout_length(env.num_envs))
        history.append((rollout.stats["imitation_return"], ppo.update(rollout)))
    return ppo, history


def play(act, seed=123, n=64):
    """Mean imitation return of a deterministic controller over one 32-step episode."""
    env = PointMassEnv(num_envs=n, seed=seed)
    obs, total = env.reset(seed=seed), 0.0
    for _ in range(env.horizon):
        obs, _, _, info = env.step(act(env, obs))
        total += info["imitation_reward"].mean()
    return total


def test_return_rises_to_near_optimal():
    ppo, history = train(35)
    returns = [r for r, _ in history]
    assert np.mean(returns[-5:]) > np.mean(returns[:3]) + 15.0, returns
    optimal = play(lambda env, obs: env.optimal_action())
    start = play(lambda env, obs: np.zeros((env.num_envs, 2)))
    learned = play(lambda env, obs: ppo.mean_action(obs))
    assert learned > start + 0.8 * (optimal - start), (start, learned, optimal)


def test_same_seed_same_numbers():
    a = train(3, seed=7)[1]
    b = train(3, seed=7)[1]
    c = train(3, seed=8)[1]
    assert a == b
    assert a != c
    assert torch.get_num_threads() == TOY_PPO["num_threads"]
