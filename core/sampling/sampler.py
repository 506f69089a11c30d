"""Samplers: the learner's view of its environments, wherever their shards run.

    sampler = make_sampler(SamplerConfig(backend="local", workers=2), env_factory, ppo_config)
    ppo = PPO(sampler.obs_dim, sampler.act_dim, ppo_config, log_std=sampler.log_std)
    sampler.reset(seed=ppo_config.seed)
    rollout = sampler.collect(ppo, T)    # all shards; observation statistics folded into ppo
    sampler.start(ppo, T); ppo.update(...); rollout = sampler.finish(ppo)   # the same, overlapped
    state = sampler.state_dict(); sampler.load_state_dict(state); sampler.close()

`LocalSampler` runs the shards one after the other in this process; `ProcessSampler`
(process_sampler.py) one worker process per shard on this machine; `RaySampler`
(ray_sampler.py) one Ray actor per shard. Both hand every shard the same weights and
merge the same way, so they learn the same policy for the same seed and worker count.
"""
import copy

import numpy as np

from ..ppo.normalizer import RunningNormalizer
from .config import SamplerConfig
from .worker import RolloutWorker, learner_weights, merge_rollouts


class Sampler:
    """Shared bookkeeping: per-shard random-stream states, weights out, rollouts in."""

    def __init__(self, config, ppo_config):
        self.config, self.ppo_config = config, ppo_config
        self.worker_states = [None] * config.workers
        self.worker_restarts = 0
        """Lost workers replaced since the sampler started (processes, Ray); logged per iteration."""
        self.restarts_this_iteration = 0

    def _count_restart(self, shard, error):
        """Book a lost worker about to be replaced; past max_worker_restarts in one iteration, fail."""
        self.restarts_this_iteration += 1
        self.worker_restarts += 1
        if self.restarts_this_iteration > self.config.max_worker_restarts:
            raise RuntimeError(f"sampling worker {shard} was lost {self.restarts_this_iteration} times in one "
                               f"iteration (last: {type(error).__name__}: {error}); giving up")

    def _describe(self, specs):
        first = specs[0]
        for s in specs[1:]:
            if (s["obs_dim"], s["act_dim"], s["log_std"]) != (first["obs_dim"], first["act_dim"], first["log_std"]):
                raise RuntimeError("the sampling workers built different environments (observation or action "
                                   "sizes differ): every node must run the same version of the project")
        self.obs_dim, self.act_dim = first["obs_dim"], first["act_dim"]
        self.num_envs = int(sum(s["num_envs"] for s in specs))
        self.log_std = None if first["log_std"] is None else np.asarray(first["log_std"])

    def collect(self, ppo, T, should_stop=None, controls=None):
        """T steps of every shard with ppo's current weights -> one Rollout (None if stopped).

        The shards' new observation statistics are folded into ppo.normalizer in shard order.
        controls: env settings the learner moves (ImitationEnv.set_controls), or None.
        """
        self.start(ppo, T, controls)
        return self.finish(ppo, should_stop)

    def start(self, ppo, T, controls=None):
        """Hand every shard ppo's current weights and T steps to collect; on the processes and
        Ray backends they start at once, so the learner may update meanwhile (the local one
        collects in finish()). One collection is in flight at a time."""
        self._send_sample(learner_weights(ppo, controls), T)

    def finish(self, ppo, should_stop=None):
        """The started collection -> one Rollout (None if should_stop() turned true; the
        shards' answers are then dropped), its statistics folded into ppo.normalizer."""
        results = self._receive_sample(should_stop)
        if results is None:
            return None
        rollouts = []
        for k, (rollout, fresh, state) in enumerate(results):
            ppo.normalizer.merge(_normalizer(fresh))
            self.worker_states[k] = state
            rollouts.append(rollout)
        return merge_rollouts(rollouts)

    def state_dict(self):
        """{"workers": [each shard's random streams]} (what a checkpoint keeps of the sampler)."""
        return {"workers": list(self._current_states())}

    def load_state_dict(self, state):
        workers = (state or {}).get("workers")
        if workers is None:  # a checkpoint of a one-shard job written before samplers had shards
            workers = [{"env": state or {}}]
        if len(workers) != self.config.workers:
            raise ValueError(f"the checkpoint has {len(workers)} sampling workers, the job {self.config.workers}")
        self._load_states(workers)
        self.worker_states = list(workers)


class LocalSampler(Sampler):
    """Every shard in this process, sampled one after the other (the default backend)."""

    def __init__(self, config, env_factory, ppo_config):
        super().__init__(config, ppo_config)
        # Shards run one after the other, so each may use the job's simulation threads.
        self.workers = [RolloutWorker(env_factory, k, config.workers, ppo_config) for k in range(config.workers)]
        self._describe([w.spec() for w in self.workers])

    def reset(self, seed=None):
        for w in self.workers:
            w.reset(seed)

    def _send_sample(self, weights, T):
        # A copy: the state_dict's tensors are the learner's own, which an update in between
        # (SamplerConfig.overlap) changes in place; the other backends pickle them at once.
        self._in_flight = (copy.deepcopy(weights), T)

    def _receive_sample(self, should_stop):
        (weights, T), self._in_flight = self._in_flight, None
        results = []
        for w in self.workers:
            r = w.sample(weights, T, should_stop)
            if r is None:
                return None
            results.append(r)
        return results

    def _current_states(self):
        return [w.state_dict() for w in self.workers]

    def _load_states(self, states):
        for w, s in zip(self.workers, states):
            w.load_state_dict(s)

    def close(self):
        for w in self.workers:
            w.close()


def _normalizer(state):
    n = RunningNormalizer(len(state["mean"]))
    n.load_state_dict(state)
    return n


def make_sampler(config, env_factory, ppo_config):
    """The sampler of `config` (SamplerConfig or None = local, one worker)."""
    config = config or SamplerConfig()
    if config.backend == "ray":
        from .ray_sampler import RaySampler

        return RaySampler(config, env_factory, ppo_config)
    if config.backend == "processes":
        from .process_sampler import ProcessSampler

        return ProcessSampler(config, env_factory, ppo_config)
    return LocalSampler(config, env_factory, ppo_config)
