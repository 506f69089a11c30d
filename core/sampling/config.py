"""Where a training job's environments run: the `sampler` section of a job config.

    {"sampler": {"backend": "ray", "workers": 4, "address": "auto"}}

`local` (the default) and `processes` need no Ray. `workers` splits the job's env.num_envs into that many
shards, each with its own environments, action noise and seeds; results depend on the
worker count but not on the backend, so a job may move between a workstation (local) and
a cluster (ray) and, with the same seed and workers, learn the same policy.
"""
import dataclasses

from ..config_util import ConfigError, from_dict

BACKENDS = ("local", "processes", "ray")


@dataclasses.dataclass(frozen=True)
class SamplerConfig:
    backend: str = "local"
    """'local': every shard in the training process, one after the other. 'processes': one
    worker process per shard on this machine (shards run at the same time). 'ray': one Ray actor per shard, on
    whatever nodes the cluster has (needs the optional Ray install, requirements-ray.txt)."""
    workers: int = 1
    """Shards the environments are split into (the job's num_envs over this many)."""
    address: str | None = None
    """Ray cluster to join: 'auto' (the cluster `ray start` made on this machine, or
    RAY_ADDRESS), 'HOST:6379', 'ray://HOST:10001'; None: join RAY_ADDRESS if set, else start
    a private Ray instance on this machine for the job. Ignored by 'local'."""
    cpus_per_worker: int = 1
    """CPUs each Ray actor reserves, and the threads each worker process or actor steps its
    simulations with."""
    max_worker_restarts: int = 3
    """A lost worker process or Ray actor is replaced and its shard re-sampled, at most this many times per
    iteration; then the iteration fails (status `failed`; --resume continues)."""
    overlap: bool = False
    """Collect each iteration while the learner updates on the one before: the workers never
    wait for the update, and each update learns from data of the policy one update older
    (core.ppo.trainer.PPO.update, lagged). The same learning on every backend (the local one
    collects when the learner asks, with the weights it was handed earlier); faster where
    the shards run outside the learner (processes, Ray)."""

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ConfigError(f"sampler.backend {self.backend!r}: choose one of {', '.join(BACKENDS)}")
        if not isinstance(self.workers, int) or self.workers < 1:
            raise ConfigError(f"sampler.workers must be an integer >= 1, got {self.workers!r}")
        if self.cpus_per_worker < 1:
            raise ConfigError("sampler.cpus_per_worker must be >= 1")
        if self.max_worker_restarts < 0:
            raise ConfigError("sampler.max_worker_restarts must be >= 0")
        if not isinstance(self.overlap, bool):
            raise ConfigError(f"sampler.overlap: expected true or false, got {self.overlap!r}")


def sampler_from_config(raw_sampler, env, saved=False):
    """The job's SamplerConfig: its `sampler` section; where that names neither backend nor
    workers (or there is none), one worker process per simulation thread (env.num_threads >= 2):
    faster than threads in one process, since the per-step Python (observations, rewards, the
    policy) runs in parallel too (0.78 against 0.63 of raw mj_step at 32 envs on 2 cores,
    bench/bench_throughput.py). One thread: local.

    A new job overlaps its collection with its updates unless its section says otherwise
    (NEW_JOB_OVERLAP, on every backend, so that the backend still does not change what is
    learned); saved: it is a job folder's config.json, whose missing `overlap` means what it
    meant then (off)."""
    raw_sampler = {} if raw_sampler is None else raw_sampler
    if not isinstance(raw_sampler, dict):
        return from_dict(SamplerConfig, raw_sampler, "sampler")  # the error names the section
    if not {"backend", "workers"} & set(raw_sampler) and env.num_threads >= 2 and env.num_envs >= env.num_threads:
        raw_sampler = {**raw_sampler, "backend": "processes", "workers": env.num_threads}
    if not saved:
        raw_sampler = {"overlap": NEW_JOB_OVERLAP, **raw_sampler}
    return from_dict(SamplerConfig, raw_sampler, "sampler")


NEW_JOB_OVERLAP = True
"""sampler.overlap of new jobs (imitation and dual). Session 28, seed 0, both cores, 10
minutes: 1.10x the samples on CMU 05_06 (68 / 39 mm against 72 / 40) and 1.19x on 05_13
(50 / 41 against 62 / 52 mm); at equal samples (one core each, side by side) no worse
(05_06 at 0.87 M: 78 / 43 against 88 / 47 mm). docs/quality-history.md, session 28."""


RESUME_FREE = ("backend", "address", "cpus_per_worker", "max_worker_restarts")
"""Sampler settings a resume may change (they move the work, not what is learned)."""
