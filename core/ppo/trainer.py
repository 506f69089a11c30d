"""The PPO learner: networks, optimizers, normalizer, RNGs, and the update step.

    ppo = PPO(obs_dim, act_dim, config)        # seeds torch and numpy from config.seed
    collector = Collector(env, ppo); collector.reset(seed=config.seed)
    rollout = collector.collect(ppo.rollout_length(env.num_envs))
    stats = ppo.update(rollout)                # epochs x minibatches, both networks
    a = ppo.mean_action(raw_obs)               # deterministic action for test time
    state = ppo.state_dict(); ppo.load_state_dict(state)   # tensors/lists only

Random streams, all seeded from config.seed and all in state_dict(): torch's global RNG
(network init), a torch.Generator (action noise), a numpy Generator (minibatch order).
"""
import json
import math

import numpy as np
import torch

from .acting import Acting
from .config import PPOConfig
from .gae import gae
from .losses import clipped_surrogate, value_loss
from .networks import GaussianPolicy, ValueNet
from .normalizer import RunningNormalizer


RATE_STEP = 1.5
"""Factor by which adapt_rate moves the learning rate per update."""
RATE_FLOOR = 0.01
"""adapt_rate never goes below this share of the configured rate."""
BEHAVIOUR_WEIGHT_MAX = 2.0
"""Cap of a lagged sample's weight pi_current / pi_behaviour (PPO.update(lagged=True)): truncated
importance sampling, as V-trace truncates its ratios, so a sample the older policy drew in
the tail of a now narrower action distribution (the curriculum's exploration switch) cannot
swamp its minibatch."""


def adapt_rate(lr, approx_kl, target_kl, max_lr):
    """The next policy learning rate: lr / RATE_STEP when the last update's approx_kl was above
    2 * target_kl, lr * RATE_STEP when below target_kl / 2, else lr; kept in
    [RATE_FLOOR * max_lr, max_lr]. The rate lives in the optimizer's param_groups, so it is in
    the checkpoint and a resume continues with it."""
    if approx_kl > 2.0 * target_kl:
        lr /= RATE_STEP
    elif approx_kl < 0.5 * target_kl:
        lr *= RATE_STEP
    return min(max(lr, RATE_FLOOR * max_lr), max_lr)


class PPO(Acting):
    """Separate Adam optimizers for policy and value (different learning rates, as in the
    paper); each minibatch takes one step of each."""

    def __init__(self, obs_dim, act_dim, config: PPOConfig, log_std=None):
        """log_std: optional per-dimension fixed log std (act_dim,) replacing config.log_std."""
        self.config, self.obs_dim, self.act_dim = config, int(obs_dim), int(act_dim)
        torch.set_num_threads(config.num_threads)
        torch.manual_seed(config.seed)
        self.policy = GaussianPolicy(obs_dim, act_dim, config.policy_hidden, config.activation,
                                     config.log_std if log_std is None else log_std)
        self.value_net = ValueNet(obs_dim, config.value_hidden, config.activation)
        self.opt_policy = torch.optim.Adam(self.policy.parameters(), lr=config.policy_lr)
        self.opt_value = torch.optim.Adam(self.value_net.parameters(), lr=config.value_lr)
        self.normalizer = RunningNormalizer(obs_dim, clip=config.obs_clip, enabled=config.normalize_obs)
        # Distinct seeds per stream so that e.g. more envs do not shift the minibatch order.
        self.generator = torch.Generator().manual_seed(config.seed + 1)
        self.rng = np.random.default_rng(config.seed + 2)

    def rollout_length(self, num_envs):
        """Steps per env per iteration: samples_per_iter rounded up to a multiple of num_envs."""
        return max(1, math.ceil(self.config.samples_per_iter / num_envs))

    # --- acting -----------------------------------------------------------------------------

    @torch.no_grad()
    def mean_action(self, obs):
        """Raw (unnormalized) obs (N, obs_dim) -> mean action (N, act_dim); statistics frozen."""
        return self.policy(torch.as_tensor(self.normalizer(obs), dtype=torch.float32)).numpy()

    # --- learning ---------------------------------------------------------------------------

    def update(self, rollout, should_stop=None, lagged=False):
        """One PPO update on a Rollout: GAE, then `epochs` passes of shuffled minibatches.

        lagged: the rollout was collected by the policy of one update before this one (the
        sampler collects the next iteration while the learner updates: SamplerConfig.overlap).
        The ratios are then clipped around the current policy, the one this update starts
        from, and each sample weighted by pi_current / pi_behaviour (capped at
        BEHAVIOUR_WEIGHT_MAX), so the trust region and the KL the learning rate follows keep
        their meaning (decoupled PPO, Hilton et al. 2021). The values and GAE stay the
        collecting value net's.

        Returns means over all minibatches: policy_loss, value_loss, approx_kl, clip_frac, and
        policy_lr (the rate the next update uses: config.target_kl adapts it); or None when
        should_stop() turned true between minibatches (the networks are then part-updated: the
        caller must not save them, but reload its last checkpoint).
        """
        cfg = self.config
        adv, ret = gae(rollout.rewards, rollout.values, rollout.dones, rollout.truncated,
                       rollout.terminal_values, rollout.last_values, cfg.gamma, cfg.gae_lambda)
        n = adv.size
        obs = torch.from_numpy(rollout.obs.reshape(n, self.obs_dim))
        actions = torch.from_numpy(rollout.actions.reshape(n, self.act_dim))
        old_logp = torch.from_numpy(rollout.logp.reshape(n)).float()
        behaviour_weights = None
        if lagged:
            with torch.no_grad():
                current_logp = self.policy.log_prob(obs, actions)
            behaviour_weights = torch.exp(current_logp - old_logp).clamp(max=BEHAVIOUR_WEIGHT_MAX)
            old_logp = current_logp
        adv = adv.reshape(n)
        if cfg.normalize_advantages and n > 1:
            adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        adv = torch.from_numpy(adv).float()
        ret = torch.from_numpy(ret.reshape(n)).float()
        n_mb = max(1, round(n / cfg.minibatch_size))
        sums = {"policy_loss": 0.0, "value_loss": 0.0, "approx_kl": 0.0, "clip_frac": 0.0}
        steps = 0
        for _ in range(cfg.epochs):
            for idx in np.array_split(self.rng.permutation(n), n_mb):
                if should_stop is not None and should_stop():
                    return None  # paper-size updates take ~10-60 s on 2 cores: stop promptly
                idx = torch.from_numpy(idx)
                logp = self.policy.log_prob(obs[idx], actions[idx])
                pl, info = clipped_surrogate(logp, old_logp[idx], adv[idx], cfg.clip,
                                             None if behaviour_weights is None else behaviour_weights[idx])
                self._step(self.opt_policy, self.policy, pl)
                vl = value_loss(self.value_net(obs[idx]), ret[idx])
                self._step(self.opt_value, self.value_net, vl)
                sums["policy_loss"] += pl.item()
                sums["value_loss"] += vl.item()
                sums["approx_kl"] += info["approx_kl"]
                sums["clip_frac"] += info["clip_frac"]
                steps += 1
        stats = {k: v / steps for k, v in sums.items()}
        if cfg.target_kl is not None:
            lr = adapt_rate(self.opt_policy.param_groups[0]["lr"], stats["approx_kl"], cfg.target_kl, cfg.policy_lr)
            for group in self.opt_policy.param_groups:
                group["lr"] = lr
        stats["policy_lr"] = self.opt_policy.param_groups[0]["lr"]
        return stats

    def _step(self, opt, net, loss):
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if self.config.max_grad_norm is not None:
            torch.nn.utils.clip_grad_norm_(net.parameters(), self.config.max_grad_norm)
        opt.step()

    # --- state ------------------------------------------------------------------------------

    def state_dict(self):
        """Everything needed to continue training bit-for-bit; tensors, numbers, strings only."""
        return {
            "policy": self.policy.state_dict(),
            "value": self.value_net.state_dict(),
            "opt_policy": self.opt_policy.state_dict(),
            "opt_value": self.opt_value.state_dict(),
            "normalizer": self.normalizer.state_dict(),
            "rng": {
                "torch": torch.get_rng_state(),
                "generator": self.generator.get_state(),
                # PCG64 state as JSON text: plain ints too big for a tensor.
                "numpy": json.dumps(self.rng.bit_generator.state),
            },
        }

    def set_log_std(self, log_std):
        """Explore with this fixed log std (act_dim,) from now on (the workers get it with the
        policy's weights: it is a buffer of the policy's state_dict)."""
        self.policy.log_std.copy_(torch.as_tensor(log_std, dtype=torch.float32).expand_as(self.policy.log_std))

    def load_weights(self, d):
        """Networks and observation normalizer of a state_dict, for a warm start: the
        optimizers start afresh (with this config's learning rates) and the RNGs keep this
        run's seed."""
        self.policy.load_state_dict(d["policy"])
        self.value_net.load_state_dict(d["value"])
        self.normalizer.load_state_dict(d["normalizer"])

    def load_state_dict(self, d):
        self.policy.load_state_dict(d["policy"])
        self.value_net.load_state_dict(d["value"])
        self.opt_policy.load_state_dict(d["opt_policy"])
        self.opt_value.load_state_dict(d["opt_value"])
        self.normalizer.load_state_dict(d["normalizer"])
        torch.set_rng_state(d["rng"]["torch"])
        self.generator.set_state(d["rng"]["generator"])
        self.rng.bit_generator.state = json.loads(d["rng"]["numpy"])
