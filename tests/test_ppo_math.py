"""The pure pieces of PPO against plain reference loops and hand-computed cases."""
import math

import numpy as np
import pytest
import torch

from core.config_util import ConfigError, from_dict, to_dict
from core.ppo import PPO, Collector, PPOConfig, RunningNormalizer, gae, ppo_config
from core.ppo.losses import clipped_surrogate, value_loss
from core.ppo.networks import GaussianPolicy
from toy_env import TOY_PPO, PointMassEnv


def gae_loop(rewards, values, dones, truncated, terminal_values, last_values, gamma, lam):
    """The textbook recursion, one env and one step at a time."""
    T, N = rewards.shape
    adv = np.zeros((T, N))
    for n in range(N):
        a = 0.0
        for t in reversed(range(T)):
            if dones[t, n]:
                next_v = terminal_values[t, n] if truncated[t, n] else 0.0
                a = 0.0  # nothing after the episode's end flows back
            else:
                next_v = values[t + 1, n] if t + 1 < T else last_values[n]
            delta = rewards[t, n] + gamma * next_v - values[t, n]
            a = delta + gamma * lam * a
            adv[t, n] = a
    return adv, adv + values


def test_gae_matches_plain_loop_with_failures_and_truncations():
    rng = np.random.default_rng(0)
    T, N = 17, 5
    rewards, values = rng.normal(size=(T, N)), rng.normal(size=(T, N))
    dones = rng.random((T, N)) < 0.2
    truncated = dones & (rng.random((T, N)) < 0.5)
    assert truncated.any() and (dones & ~truncated).any()
    terminal_values, last_values = rng.normal(size=(T, N)), rng.normal(size=N)
    got = gae(rewards, values, dones, truncated, terminal_values, last_values, 0.95, 0.9)
    want = gae_loop(rewards, values, dones, truncated, terminal_values, last_values, 0.95, 0.9)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-12)
    np.testing.assert_allclose(got[1], want[1], rtol=1e-12)


def test_gae_hand_computed_truncation_bootstrap():
    # One env, two steps, truncated after the 2nd: A_1 = r + g*V_term - V_1, A_0 = d_0 + g*l*A_1.
    g, lam = 0.5, 0.5
    adv, ret = gae(np.array([[1.0], [2.0]]), np.array([[0.0], [1.0]]), np.array([[False], [True]]),
                   np.array([[False], [True]]), np.array([[0.0], [4.0]]), np.array([100.0]), g, lam)
    a1 = 2.0 + g * 4.0 - 1.0  # bootstrapped from the terminal obs, not last_values
    a0 = (1.0 + g * 1.0 - 0.0) + g * lam * a1
    np.testing.assert_allclose(adv[:, 0], [a0, a1])
    np.testing.assert_allclose(ret[:, 0], [a0, a1 + 1.0])
    # The same end as a failure: no bootstrap at all.
    adv_f, _ = gae(np.array([[1.0], [2.0]]), np.array([[0.0], [1.0]]), np.array([[False], [True]]),
                   np.array([[False], [False]]), np.array([[0.0], [4.0]]), np.array([100.0]), g, lam)
    assert adv_f[1, 0] == pytest.approx(2.0 - 1.0)


def test_normalizer_matches_numpy_over_uneven_batches():
    rng = np.random.default_rng(1)
    data = rng.normal(3.0, 2.0, size=(1000, 4)) * np.array([1, 10, 0.1, 1])
    norm = RunningNormalizer(4, clip=1e9)
    for chunk in np.array_split(data, [1, 7, 300, 301, 999]):
        norm.update(chunk)
    np.testing.assert_allclose(norm.mean, data.mean(0), rtol=1e-12)
    np.testing.assert_allclose(norm.var, data.var(0), rtol=1e-10)
    z = norm(data)
    np.testing.assert_allclose(z.mean(0), 0, atol=1e-5)
    np.testing.assert_allclose(z.std(0), 1, atol=1e-4)
    # clip and state round trip
    clipped = RunningNormalizer(4, clip=0.5)
    clipped.load_state_dict({**norm.state_dict(), "clip": 0.5})
    assert np.abs(clipped(data)).max() == pytest.approx(0.5)
    fresh = RunningNormalizer(4)
    fresh.load_state_dict(norm.state_dict())
    np.testing.assert_array_equal(fresh(data), norm(data))


def test_clipped_surrogate_hand_computed():
    logp = torch.log(torch.tensor([1.5, 0.5, 1.1]))
    old = torch.zeros(3)
    adv = torch.tensor([1.0, -1.0, 2.0])
    loss, info = clipped_surrogate(logp, old, adv, clip=0.2)
    # min(r*A, clip(r)*A): 1.2*1, 0.8*(-1)... min(-0.5, -0.8) = -0.8, 1.1*2
    assert loss.item() == pytest.approx(-(1.2 - 0.8 + 2.2) / 3)
    assert info["clip_frac"] == pytest.approx(2 / 3)
    assert value_loss(torch.tensor([1.0, 3.0]), torch.tensor([0.0, 0.0])).item() == pytest.approx(5.0)


def test_clipped_surrogate_weights_samples_collected_by_an_older_policy():
    logp = torch.log(torch.tensor([1.5, 0.5, 1.1]))
    adv = torch.tensor([1.0, -1.0, 2.0])
    loss, _ = clipped_surrogate(logp, torch.zeros(3), adv, clip=0.2, behaviour_weights=torch.tensor([2.0, 1.0, 0.5]))
    assert loss.item() == pytest.approx(-(2.0 * 1.2 - 0.8 + 0.5 * 2.2) / 3)


def test_a_lagged_update_on_data_of_the_current_policy_is_the_plain_update():
    """PPO.update(lagged=True) clips around the current policy and reweights by pi_current /
    pi_behaviour: with data the current policy collected, that is the plain update (float
    rounding apart); with an older policy's data it is not."""
    env = PointMassEnv(seed=0)
    config = ppo_config("fast", **TOY_PPO)
    plain, lagged = (PPO(env.obs_dim, env.act_dim, config) for _ in range(2))
    lagged.load_state_dict(plain.state_dict())
    collector = Collector(env, plain)
    collector.reset(seed=0)
    rollout = collector.collect(plain.rollout_length(env.num_envs))
    a, b = plain.update(rollout), lagged.update(rollout, lagged=True)
    assert a["policy_loss"] == pytest.approx(b["policy_loss"], rel=1e-4, abs=1e-6)
    for p, q in zip(plain.policy.parameters(), lagged.policy.parameters()):
        torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-5)
    # Both now stand one update past the policy that collected `rollout`: the lagged update
    # clips around where it stands, the plain one around the collector, and they part.
    plain.update(rollout)
    lagged.update(rollout, lagged=True)
    assert any(not torch.allclose(p, q, rtol=1e-3, atol=1e-4)
               for p, q in zip(plain.policy.parameters(), lagged.policy.parameters()))


def test_policy_log_prob_matches_torch_normal_and_std_is_fixed():
    torch.manual_seed(0)
    pol = GaussianPolicy(3, 2, (8,), "tanh", -2.3)
    obs, act = torch.randn(5, 3), torch.randn(5, 2)
    ref = torch.distributions.Normal(pol(obs), math.exp(-2.3)).log_prob(act).sum(-1)
    torch.testing.assert_close(pol.log_prob(obs, act), ref)
    a, lp = pol.sample(obs, torch.Generator().manual_seed(0))
    torch.testing.assert_close(lp, pol.log_prob(obs, a))
    assert "log_std" not in dict(pol.named_parameters()) and "log_std" in pol.state_dict()


def test_config_presets_and_unknown_keys():
    paper = ppo_config("paper")
    assert (paper.gamma, paper.gae_lambda, paper.clip, paper.samples_per_iter, paper.minibatch_size,
            paper.epochs, paper.policy_hidden, paper.value_hidden, paper.policy_lr, paper.value_lr,
            paper.log_std, paper.activation) == (0.95, 0.95, 0.2, 50000, 2048, 10, (512, 256), (512, 256),
                                                 5e-5, 3e-4, -2.3, "relu")
    fast = ppo_config("fast", seed=4)
    assert fast.samples_per_iter < paper.samples_per_iter and fast.seed == 4
    assert from_dict(PPOConfig, to_dict(fast)) == fast  # JSON lists come back as tuples
    with pytest.raises(ConfigError, match="'gamma_'"):
        from_dict(PPOConfig, {"gamma_": 0.9})
    with pytest.raises(ConfigError, match="preset"):
        ppo_config("slow")
    with pytest.raises(ConfigError, match="activation"):
        ppo_config(activation="swish")


def test_config_types_are_checked_with_the_key_named():
    with pytest.raises(ConfigError, match=r"PPOConfig.gamma: expected float"):
        from_dict(PPOConfig, {"gamma": "0.9"})
    with pytest.raises(ConfigError, match=r"PPOConfig.epochs: expected int"):
        from_dict(PPOConfig, {"epochs": True})
    with pytest.raises(ConfigError, match=r"policy_hidden\[1\]: expected int"):
        from_dict(PPOConfig, {"policy_hidden": [64, 6.5]})
    cfg = from_dict(PPOConfig, {"gamma": 1, "max_grad_norm": None, "policy_hidden": [8]})
    assert cfg.gamma == 1.0 and isinstance(cfg.gamma, float) and cfg.policy_hidden == (8,)
