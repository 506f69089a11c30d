"""Shared by the backend tests: the same humanoid job on two backends, compared."""
import pytest

from conftest import mocap
from core.jobs import Budget, read_progress, run_training
from core.sampling import SamplerConfig
from core.training import build_problem, env_shards, resolve

TIMING = {"wall_s", "time", "steps_per_s", "eta_s", "rollout_s", "update_s"}


def numbers(job_dir):
    """progress.jsonl without the timings (what must not depend on where the envs ran)."""
    return [{k: v for k, v in r.items() if k not in TIMING} for r in read_progress(job_dir)]


def humanoid_iterations_match(tmp_path, backends, seed, iterations=2):
    """Two iterations of a 4-env 05_06 job with 2 workers on each backend; the learning
    figures agree to float tolerance (the shards' math is the same, the summation order not)."""
    job = resolve({"clip": str(mocap("cmu/amc/05_06.amc")), "asf": str(mocap("cmu/asf/08.asf")),
                   "env": {"num_envs": 4, "num_threads": 1}, "ppo": {"samples_per_iter": 256}, "seed": seed})
    clip, hum, ref = build_problem(job)
    for backend in backends:
        res = run_training(env_shards(job, hum, ref), job.ppo, Budget(iterations=iterations), tmp_path / backend,
                           job_config=job.identity(), sampler=SamplerConfig(backend=backend, workers=2))
        assert res.state == "done" and res.samples == iterations * 256
    first, other = (numbers(tmp_path / b) for b in backends)
    for a, b in zip(first, other):
        for key in ("reward_mean", "imitation_return", "episode_len", "policy_loss", "value_loss"):
            assert a[key] == pytest.approx(b[key], rel=1e-5, abs=1e-7), key
