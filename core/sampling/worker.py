"""One shard of a job's environments and the copy of the policy that acts in it.

    shards = EnvShards(functools.partial(make_env, job, hum, ref), num_envs=32, seed=0, threaded=True)
    w = RolloutWorker(shards, shard=1, workers=2, ppo_config=cfg)
    w.reset(seed=cfg.seed)
    rollout, fresh, state = w.sample(learner_weights(ppo), T)

The same class runs in the training process (the local backend) and as a Ray actor, so a
shard samples the same data wherever it runs. Shard k draws its episodes from env seed
seed + k * SHARD_SEED_STRIDE and its action noise from ppo seed + 1 + k * SHARD_SEED_STRIDE:
shard 0 of a one-worker job uses exactly the streams of the learner itself.

Observation statistics: the worker normalizes with the learner's statistics of the start of
the iteration, updated step by step with its own observations (as a single process does),
and hands back the statistics of its new observations alone (`fresh`), which the learner
folds in (RunningNormalizer.merge), shard by shard.
"""
import dataclasses
from typing import Callable

import numpy as np
import torch

from ..ppo.acting import Acting
from ..ppo.networks import GaussianPolicy, ValueNet
from ..ppo.normalizer import RunningNormalizer
from ..ppo.rollout import Collector, Rollout

SHARD_SEED_STRIDE = 7919
"""Seed offset between shards (a prime, so shard streams do not line up with user seeds 0, 1, 2...)."""


@dataclasses.dataclass(frozen=True)
class EnvShards:
    """How to build a job's training environments split into shards; picklable, so a Ray
    worker on another machine builds its shard from it (humanoid and reference travel in it).

    make(num_envs=..., seed=..., [num_threads=...]) -> VecEnv (core.ppo.rollout).
    """

    make: Callable
    num_envs: int
    seed: int = 0
    threaded: bool = False
    """make() takes num_threads (the imitation envs step their simulations on a thread pool)."""
    num_threads: int = 1

    def sizes(self, workers):
        """Environments of each shard: num_envs split as evenly as possible."""
        if workers > self.num_envs:
            raise ValueError(f"sampler.workers ({workers}) is more than env.num_envs ({self.num_envs}): "
                             "every worker needs at least one environment")
        return [len(a) for a in np.array_split(np.arange(self.num_envs), workers)]

    def build(self, shard, workers, num_threads=None):
        kwargs = {"num_envs": self.sizes(workers)[shard], "seed": shard_seed(self.seed, shard)}
        if self.threaded:
            kwargs["num_threads"] = num_threads or self.num_threads
        return self.make(**kwargs)


def shard_seed(seed, shard):
    return int(seed) + SHARD_SEED_STRIDE * int(shard)


class _TrackingNormalizer(RunningNormalizer):
    """The statistics to act with, plus those of this worker's observations alone (`fresh`)."""

    def __init__(self, dim, clip, enabled):
        super().__init__(dim, clip=clip, enabled=enabled)
        self.fresh = RunningNormalizer(dim, clip=clip, enabled=enabled)

    def update(self, x):
        super().update(x)
        self.fresh.update(x)


class RolloutWorker(Acting):
    """A shard's VecEnv, a policy/value copy and its own noise stream; Collector semantics
    (act and value, the Collector's agent protocol, come from Acting)."""

    def __init__(self, env_factory, shard, workers, ppo_config, num_threads=None):
        """env_factory: EnvShards, or a plain () -> VecEnv when there is a single worker."""
        if isinstance(env_factory, EnvShards):
            self.env = env_factory.build(shard, workers, num_threads)
        elif workers == 1:
            self.env = env_factory()
        else:
            raise ValueError("more than one sampling worker needs an EnvShards recipe, not a plain env factory")
        cfg = self.config = ppo_config
        self.shard = int(shard)
        if num_threads:
            torch.set_num_threads(int(num_threads))
        env = self.env
        self.obs_dim, self.act_dim, self.num_envs = env.obs_dim, env.act_dim, env.num_envs
        self.log_std = env.action_log_std(cfg.log_std) if hasattr(env, "action_log_std") else None
        self.policy = GaussianPolicy(env.obs_dim, env.act_dim, cfg.policy_hidden, cfg.activation,
                                     cfg.log_std if self.log_std is None else self.log_std)
        self.value_net = ValueNet(env.obs_dim, cfg.value_hidden, cfg.activation)
        self.normalizer = _TrackingNormalizer(env.obs_dim, cfg.obs_clip, cfg.normalize_obs)
        self.generator = torch.Generator().manual_seed(shard_seed(cfg.seed, shard) + 1)
        self.collector = Collector(env, self)

    def spec(self):
        """What the learner needs to build its networks: obs_dim, act_dim, num_envs, log_std."""
        log_std = None if self.log_std is None else np.asarray(self.log_std, dtype=np.float64).tolist()
        return {"obs_dim": self.obs_dim, "act_dim": self.act_dim, "num_envs": self.num_envs, "log_std": log_std}

    # --- sampling ---------------------------------------------------------------------------

    def reset(self, seed=None):
        """New episodes in every env: from the shard's seed of `seed`, or (None) the env's RNG."""
        self.collector.reset(seed=None if seed is None else shard_seed(seed, self.shard))

    def sample(self, weights, T, should_stop=None):
        """Collect T steps with the learner's `weights` (learner_weights()).

        Returns (Rollout, fresh normalizer state, worker state), or None if should_stop()
        turned true (the partial data is dropped).
        """
        self.policy.load_state_dict(_as_tensors(weights["policy"]))
        self.value_net.load_state_dict(_as_tensors(weights["value"]))
        self.normalizer.load_state_dict(weights["normalizer"])
        if weights.get("env") and hasattr(self.env, "set_controls"):
            self.env.set_controls(**weights["env"])
        self.normalizer.fresh = RunningNormalizer(self.obs_dim, clip=self.config.obs_clip,
                                                  enabled=self.config.normalize_obs)
        rollout = self.collector.collect(T, should_stop=should_stop)
        if rollout is None:
            return None
        return rollout, self.normalizer.fresh.state_dict(), self.state_dict()

    def state_dict(self):
        """The shard's random streams (env episodes, action noise): tensors and JSON-able values."""
        env_state = self.env.state_dict() if hasattr(self.env, "state_dict") else {}
        return {"env": env_state, "noise": self.generator.get_state()}

    def load_state_dict(self, state):
        if hasattr(self.env, "load_state_dict"):
            self.env.load_state_dict(state.get("env") or {})
        if state.get("noise") is not None:
            self.generator.set_state(torch.as_tensor(state["noise"], dtype=torch.uint8))

    def close(self):
        if hasattr(self.env, "close"):
            self.env.close()


def learner_weights(ppo, controls=None):
    """What a worker needs of the learner each iteration (CPU tensors and floats only), and
    the env settings the learner moves (`controls`: ImitationEnv.set_controls' arguments)."""
    return {"policy": ppo.policy.state_dict(), "value": ppo.value_net.state_dict(),
            "normalizer": ppo.normalizer.state_dict(), "env": dict(controls or {})}


def weights_as_arrays(weights):
    """learner_weights() with the networks' tensors as numpy copies. Over a multiprocessing
    pipe a tensor travels as a handle to shared memory (torch registers that reduction), so
    the worker would read the learner's parameters as they are *now*, and an overlapped
    update (SamplerConfig.overlap) changes them while the worker collects."""
    return {**weights, **{k: {name: t.detach().numpy().copy() for name, t in weights[k].items()}
                          for k in ("policy", "value")}}


def _as_tensors(state):
    """A state_dict of tensors or numpy arrays (weights_as_arrays) -> tensors."""
    return {name: torch.as_tensor(v) for name, v in state.items()}


def merge_rollouts(rollouts):
    """Shard rollouts (same T) -> one Rollout over all their envs, in shard order.

    Stats are recombined exactly: step means weighted by each shard's samples, episode means
    by its finished episodes, counts summed.
    """
    if len(rollouts) == 1:
        return rollouts[0]
    arrays = {f.name: np.concatenate([getattr(r, f.name) for r in rollouts], axis=1)
              for f in dataclasses.fields(Rollout) if f.name not in ("last_values", "stats")}
    last_values = np.concatenate([r.last_values for r in rollouts])
    samples = np.array([r.num_samples for r in rollouts], dtype=np.float64)
    stats = [r.stats for r in rollouts]
    episodes = np.array([s["episodes"] for s in stats], dtype=np.float64)

    def by_samples(key):
        return float(np.dot(samples, [s[key] for s in stats]) / samples.sum())

    def by_episodes(key):
        if episodes.sum() == 0:
            return None
        return float(sum(e * s[key] for e, s in zip(episodes, stats) if e) / episodes.sum())

    names = sorted({k for s in stats for k in s["terms"]})
    merged = {
        "reward_mean": by_samples("reward_mean"),
        "terms": {k: float(np.dot(samples, [s["terms"].get(k, 0.0) for s in stats]) / samples.sum()) for k in names},
        "residual_force_mean": None if stats[0]["residual_force_mean"] is None else by_samples("residual_force_mean"),
        "unstable": int(sum(s["unstable"] for s in stats)),
        "episodes": int(episodes.sum()),
        "return": by_episodes("return"),
        "imitation_return": by_episodes("imitation_return"),
        "episode_len": by_episodes("episode_len"),
    }
    return Rollout(last_values=last_values, stats=merged, **arrays)
