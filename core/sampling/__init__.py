"""Sampling backends of training jobs: where the batched environments run.

    config.py        SamplerConfig (job config `sampler`: backend local|processes|ray, workers, address)
    worker.py        EnvShards (picklable env recipe), RolloutWorker (one shard + policy copy),
                     merge_rollouts
    sampler.py       Sampler, LocalSampler, make_sampler
    process_sampler.py  ProcessSampler: one spawned worker process per shard (no Ray)
    ray_sampler.py   RaySampler: one Ray actor per shard, lost workers replaced (optional Ray)
"""
from .config import SamplerConfig
from .sampler import LocalSampler, make_sampler
from .worker import EnvShards, RolloutWorker, merge_rollouts

__all__ = ["EnvShards", "LocalSampler", "RolloutWorker", "SamplerConfig", "make_sampler", "merge_rollouts"]
