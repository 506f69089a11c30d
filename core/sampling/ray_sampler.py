"""The Ray backend: one Ray actor per shard, on any node of the cluster.

Each iteration the learner puts its weights in the object store once, every actor samples
its shard (the same RolloutWorker code as the local backend), and the learner gathers the
rollouts as they arrive. A worker lost mid-iteration (process killed, node gone) is replaced
by a new actor that takes the shard's random streams as they were at the start of the
iteration; its shard is sampled again (new episodes: the simulation state of the lost
process is gone) and the iteration completes with all its samples. After
max_worker_restarts replacements in one iteration the iteration fails instead.
"""
from ..ray_cluster import actor_options, connect
from .sampler import Sampler
from .worker import RolloutWorker


class RaySampler(Sampler):
    def __init__(self, config, env_factory, ppo_config):
        super().__init__(config, ppo_config)
        self.ray = connect(config.address)
        self.env_factory = self.ray.put(env_factory)
        self._remote = self.ray.remote(RolloutWorker).options(**actor_options(config.cpus_per_worker))
        self.actors = [self._start(k) for k in range(config.workers)]
        self._describe(self.ray.get([a.spec.remote() for a in self.actors]))

    def _start(self, shard):
        return self._remote.remote(self.env_factory, shard, self.config.workers, self.ppo_config,
                                   num_threads=self.config.cpus_per_worker)

    def reset(self, seed=None):
        self.ray.get([a.reset.remote(seed) for a in self.actors])

    def _replace(self, shard, error):
        """A new actor for `shard`, with its random streams of the start of the iteration."""
        self._count_restart(shard, error)
        try:
            self.ray.kill(self.actors[shard])
        except Exception:  # already gone with its node
            pass
        actor = self._start(shard)
        if self.worker_states[shard] is not None:
            self.ray.get(actor.load_state_dict.remote(self.worker_states[shard]))
        self.ray.get(actor.reset.remote(None))
        self.actors[shard] = actor
        return actor

    def _send_sample(self, weights, T):
        self.restarts_this_iteration = 0
        weights_ref = self.ray.put(weights)
        pending = {self.actors[k].sample.remote(weights_ref, T): k for k in range(len(self.actors))}
        self._in_flight = (weights_ref, T, pending)

    def _receive_sample(self, should_stop):
        ray = self.ray
        from ray.exceptions import RayActorError

        (weights_ref, T, pending), self._in_flight = self._in_flight, None
        results = [None] * len(self.actors)
        while pending:
            if should_stop is not None and should_stop():
                return None  # the actors finish their shard and the result is dropped
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.2)
            for ref in ready:
                k = pending.pop(ref)
                try:
                    results[k] = ray.get(ref)
                except RayActorError as e:
                    actor = self._replace(k, e)
                    pending[actor.sample.remote(weights_ref, T)] = k
        return results

    def _current_states(self):
        if any(s is None for s in self.worker_states):  # before the first iteration
            return self.ray.get([a.state_dict.remote() for a in self.actors])
        return self.worker_states

    def _load_states(self, states):
        self.ray.get([a.load_state_dict.remote(s) for a, s in zip(self.actors, states)])

    def close(self):
        for a in self.actors:
            try:
                self.ray.kill(a)
            except Exception:
                pass
        self.actors = []

