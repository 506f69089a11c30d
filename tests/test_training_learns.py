"""A short real RFC training on the humanoid: the imitation return rises.

Seeded and single-threaded in torch, so the numbers are the same on every run of the same
machine and library versions; 24 iterations (~98k samples of RFC-Implicit) rise 8.3 -> 11.3 with the fast preset.
"""
import json

import numpy as np

from core.jobs import Budget, read_progress, run_training
from core.ppo.config import ppo_config
from core.training import build_problem, make_env, resolve
from conftest import mocap


def test_rfc_implicit_return_rises_on_ballet(tmp_path):
    job = resolve({"clip": str(mocap("cmu/amc/05_06.amc")), "asf": str(mocap("cmu/asf/08.asf")),
                   "env": {"num_envs": 32, "num_threads": 2}, "seed": 1})
    clip, hum, ref = build_problem(job)
    # 14 iterations (57 k samples): the return's mean over the last 4 is 1.42x the first 4's and
    # episodes 18.5 frames against 12.9 (seed 1, session 19, the KL-following rate; session 18's
    # fixed 1e-4: 1.29x, 16.3 frames)
    result = run_training(lambda: make_env(job, hum, ref), job.ppo, Budget(iterations=14), tmp_path / "job",
                          job_config=job.identity())
    assert result.state == "done"
    recs = read_progress(tmp_path / "job")
    first = np.mean([r["imitation_return"] for r in recs[:4]])
    last = np.mean([r["imitation_return"] for r in recs[-4:]])
    first_len = np.mean([r["episode_len"] for r in recs[:4]])
    last_len = np.mean([r["episode_len"] for r in recs[-4:]])
    print(json.dumps({"first": first, "last": last, "first_len": first_len, "last_len": last_len}))
    assert last > 1.1 * first
    assert last_len > first_len
