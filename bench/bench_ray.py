"""Sampling on Ray against the local backend: samples per second and the overhead ratio.

On the 05_06 humanoid (RFC-Implicit, fast preset, the job's 32 envs), side by side in one
process, rounds interleaved so that machine noise hits every setting alike:

  local 1       the default: one shard of 32 envs in the training process (2 sim threads)
  local 2       two shards of 16 in the training process, one after the other (2 threads each):
                the same data as Ray with 2 workers, without Ray
  ray 2         two Ray actors of 16 envs each (1 CPU, 1 sim thread each) on a local Ray
                instance (ray.init(num_cpus=2)): the whole per-iteration round trip (weights
                through the object store, rollouts back, normalizer merge)

Each round is one PPO iteration's collection (samples_per_iter steps; no update, so the
figure is the sampler's); samples per second = all samples of a setting over all its rounds.
The overhead ratio is ray 2 / local 1 on this 2-core machine: both use both cores, so it is
what Ray costs (serialization, scheduling, one process per actor), not what it gains.
Last, a model of N machines like this one: the collection divides over the nodes, the PPO
update (on the learner, serial) and Ray's per-iteration cost do not (Amdahl); the fast
preset's small batches make the update a large share, so larger samples_per_iter (the
paper's 50,000) is what lets a cluster pay off.

Run: .venv/bin/python bench/bench_ray.py [--rounds 6] [--samples 4096] [--envs 32]
"""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402
import ray  # noqa: E402

from core.cli import default_mocap_dir  # noqa: E402
from core.ppo.trainer import PPO  # noqa: E402
from core.ray_cluster import init_local  # noqa: E402
from core.sampling import SamplerConfig, make_sampler  # noqa: E402
from core.training import build_problem, env_shards, resolve  # noqa: E402


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--rounds", type=int, default=6)
    p.add_argument("--samples", type=int, default=4096, help="samples per iteration (collected per round)")
    p.add_argument("--envs", type=int, default=32)
    args = p.parse_args()
    mocap = default_mocap_dir()
    job = resolve({"clip": os.path.join(mocap, "cmu/amc/05_06.amc"), "asf": os.path.join(mocap, "cmu/asf/08.asf"),
                   "env": {"num_envs": args.envs, "num_threads": 2}, "ppo": {"samples_per_iter": args.samples}})
    clip, hum, ref = build_problem(job)
    shards = env_shards(job, hum, ref)
    t = time.perf_counter()
    init_local(num_cpus=2)
    print(f"ray.init: {time.perf_counter() - t:.1f} s")
    settings = {"local 1": SamplerConfig(), "local 2": SamplerConfig(workers=2),
                "ray 2": SamplerConfig(backend="ray", workers=2)}
    samplers, learners = {}, {}
    for name, cfg in settings.items():
        t = time.perf_counter()
        s = samplers[name] = make_sampler(cfg, shards, job.ppo)
        learners[name] = PPO(s.obs_dim, s.act_dim, job.ppo, log_std=s.log_std)
        s.reset(seed=0)
        s.collect(learners[name], 8)  # warm up: first steps, actor start, object store
        print(f"{name}: ready in {time.perf_counter() - t:.1f} s")
    T = learners["local 1"].rollout_length(args.envs)
    times = {name: [] for name in settings}
    for _ in range(args.rounds):
        for name, s in samplers.items():
            t = time.perf_counter()
            r = s.collect(learners[name], T)
            times[name].append(time.perf_counter() - t)
            assert r.num_samples == T * args.envs
    print(f"\n{args.rounds} rounds of {T * args.envs} samples (05_06, {args.envs} envs, RFC-Implicit), interleaved")
    print(f"{'setting':10s} {'samples/s':>10s} {'median round s':>15s}")
    rate = {}
    for name, ts in times.items():
        rate[name] = args.rounds * T * args.envs / sum(ts)
        print(f"{name:10s} {rate[name]:10.0f} {np.median(ts):15.3f}")
    print(f"\nratio ray 2 / local 1: {rate['ray 2'] / rate['local 1']:.2f}")
    print(f"ratio ray 2 / local 2: {rate['ray 2'] / rate['local 2']:.2f}")
    # Across N nodes (a model from these figures, not a measurement): sampling divides over the
    # nodes, the PPO update stays on the learner (serial), Ray's per-iteration cost stays.
    learner = learners["local 1"]
    updates = []
    for _ in range(3):
        t = time.perf_counter()
        learner.update(r)
        updates.append(time.perf_counter() - t)
    t_collect, t_update = float(np.median(times["local 1"])), float(np.median(updates))
    t_overhead = max(0.0, float(np.median(times["ray 2"])) - t_collect)
    print(f"\nper iteration: collect {t_collect:.2f} s (local 1), PPO update {t_update:.2f} s, "
          f"Ray overhead {t_overhead:.2f} s")
    print("expected speed-up with N machines like this one (collect / N + update + overhead):")
    for n in (1, 2, 4, 8, 16):
        speedup = (t_collect + t_update) / (t_collect / n + t_update + t_overhead)
        print(f"  N = {n:2d}: {speedup:4.1f}x")
    for s in samplers.values():
        s.close()
    ray.shutdown()


if __name__ == "__main__":
    main()
