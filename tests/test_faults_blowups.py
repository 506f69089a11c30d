"""Blow-ups on the real humanoid (synthetic walk): NaN, infinite and huge actions, a policy
file with NaN weights, a clip of 3 frames and one of 10 minutes at 120 Hz (memory bounded)."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import torch

from core import cli
from core.errors import JobFileError
from core.jobs.checkpoint import load_policy
from core.mocap.synthetic import write_walk_bvh
from core.training import build_problem, make_env, resolve
from faults import record

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def walk_env(tmp_path_factory):
    clip = write_walk_bvh(str(tmp_path_factory.mktemp("walk") / "walk.bvh"), frames=60)
    job = resolve({"clip": clip, "env": {"num_envs": 2, "num_threads": 1}})
    _, hum, ref = build_problem(job)
    return make_env(job, hum, ref)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e30])
def test_nan_infinite_or_huge_actions_never_reach_the_policy_as_nan(walk_env, bad):
    env = walk_env
    env.reset(seed=0)
    actions = np.zeros((2, env.act_dim))
    actions[0] = bad  # env 0 gets the bad action, env 1 a sane one
    obs, reward, done, info = env.step(actions)
    assert np.isfinite(obs).all() and np.isfinite(reward).all()
    assert np.isfinite(info["terminal_obs"]).all()
    if bad == 1e30:  # a real blow-up of the simulation: that episode ends as unstable
        assert done[0] and info["unstable"][0]
    assert not done[1] and not info["unstable"][1], "the other environment is untouched"
    obs, reward, done, info = env.step(np.zeros((2, env.act_dim)))
    assert np.isfinite(obs).all() and np.isfinite(reward).all(), "the env goes on after it"
    record("NaN / inf / huge actions", lost="the blown-up episode (ended as unstable)" if bad == 1e30 else None)


def test_a_policy_file_with_nan_weights_is_refused_naming_it(tmp_path):
    from core.ppo import PPO, ppo_config
    from core.jobs.checkpoint import save_policy

    ppo = PPO(4, 2, ppo_config("fast", policy_hidden=(8,), value_hidden=(8,)))
    with torch.no_grad():
        next(ppo.policy.parameters()).fill_(float("nan"))
    save_policy(tmp_path, ppo)
    with pytest.raises(JobFileError, match=r"policy.pt: the policy holds NaN or infinite values"):
        load_policy(tmp_path)
    record("NaN weights in policy.pt", survived=1, lost="the policy (refused in one line)")


def test_a_three_frame_clip_is_one_error_line_and_writes_nothing(tmp_path, capsys):
    clip = write_walk_bvh(str(tmp_path / "short.bvh"), frames=3)
    job = tmp_path / "job"
    assert cli.main(["train", "--clip", clip, "--job-dir", str(job), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "too short" in err and err.count("\n") == 1, err
    assert not job.exists()
    record("a clip of 3 frames", survived=1, lost=None)


# Peak memory of reading a clip and building the humanoid and reference from it, in a fresh
# process (ru_maxrss of this one would count whatever the test session holds).
MEASURE = """
import json, resource, sys
sys.path.insert(0, sys.argv[2])
from core.training import build_problem, resolve
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
clip, hum, ref = build_problem(resolve({"clip": sys.argv[1]}))
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"grew_mb": (after - before) / 1024, "frames": int(ref.num_frames) if hasattr(ref, "num_frames") else None,
                  "duration_s": clip.duration_s}))
"""


def test_a_ten_minute_clip_at_120_hz_builds_with_bounded_memory(tmp_path):
    clip = write_walk_bvh(str(tmp_path / "long.bvh"), frames=10 * 60 * 120, fps=120.0)
    size_mb = os.path.getsize(clip) / 1e6
    proc = subprocess.run([sys.executable, "-c", MEASURE, clip, str(ROOT)], capture_output=True, text=True,
                          timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert abs(out["duration_s"] - 600.0) < 0.1
    # The 72,000 frames of the file are ~36 MB as float64; the build keeps a few copies at
    # most (parsed, resampled to 30 Hz, the reference): no more than ~12x the file's text.
    assert out["grew_mb"] < 12 * size_mb, out
    record(f"a clip of 10 minutes at 120 Hz (memory +{out['grew_mb']:.0f} MB for a {size_mb:.0f} MB file)", lost=None)
