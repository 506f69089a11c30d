"""How far one PPO update moves a dual (synthesizer) job's policy, on its own checkpoint.

    python bench/bench_ppo_update.py models/cmu_locomotion/control --iterations 3

Loads the job's checkpoint (networks, optimizers, normalizer), collects one iteration with its
sampler as training does, and prints:
  - the largest difference between the log-probabilities stored at collection and the
    learner's for the same actions (should be ~1e-5: the sampler acts with the learner's policy);
  - per update: the logged stats (approx_kl is the k3 estimate on the batch being fitted,
    averaged over the update) beside the exact KL of the update, 0.5 sum_d (delta mu_d / std_d)^2
    averaged over the batch's states, and the action dimensions that carry most of it.
Reads the job folder only (nothing is written). Session 16 (candidate phase 2c, iteration 347):
exact KL 0.11-0.15 per update spread over all 66 dimensions, logged approx_kl 0.17-0.35.
"""
import argparse
import json
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from core.jobs.checkpoint import load_for_resume  # noqa: E402
from core.ppo.trainer import PPO  # noqa: E402
from core.sampling import make_sampler  # noqa: E402
from core.synthesis.job import build_dual, dual_env_shards, resolve_dual  # noqa: E402


def exact_kl_per_dim(ppo, obs, update):
    """(act_dim,) KL of the fixed-std Gaussian policy across `update()`, averaged over obs (B, obs_dim)."""
    with torch.no_grad():
        before = ppo.policy(obs).numpy()
    stats = update()
    with torch.no_grad():
        after = ppo.policy(obs).numpy()
    shift = (after - before) / np.exp(ppo.policy.log_std.numpy())
    return 0.5 * (shift ** 2).mean(axis=0), stats


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job_dir")
    ap.add_argument("--iterations", type=int, default=3)
    args = ap.parse_args()
    with open(os.path.join(args.job_dir, "config.json")) as f:
        job = resolve_dual(json.load(f), saved=True, job_dir=args.job_dir)
    sampling = make_sampler(job.sampler, dual_env_shards(job, build_dual(job)), job.ppo)
    ppo = PPO(sampling.obs_dim, sampling.act_dim, job.ppo, log_std=sampling.log_std)
    (_, ppo_state, _), _ = load_for_resume(args.job_dir, set_aside=False)  # reads, never renames
    ppo.load_state_dict(ppo_state)
    sampling.reset(seed=job.seed)
    T = ppo.rollout_length(sampling.num_envs)
    try:
        for it in range(args.iterations):
            rollout = sampling.collect(ppo, T)
            n = rollout.rewards.size
            obs = torch.from_numpy(rollout.obs.reshape(n, -1))
            actions = torch.from_numpy(rollout.actions.reshape(n, -1))
            with torch.no_grad():
                gap = np.abs(ppo.policy.log_prob(obs, actions).numpy() - rollout.logp.reshape(n)).max()
            kl, stats = exact_kl_per_dim(ppo, obs, lambda: ppo.update(rollout))
            top = np.argsort(-kl)[:5]
            print(f"update {it}: {n} samples, stored-logp gap {gap:.1e}, logged approx_kl {stats['approx_kl']:.3f} "
                  f"clip_frac {stats['clip_frac']:.3f}, exact KL {kl.sum():.3f}; largest dims "
                  + ", ".join(f"{d}: {kl[d]:.3f}" for d in top), flush=True)
    finally:
        sampling.close()


if __name__ == "__main__":
    main()
