"""Evaluations (and so Bake) in a finer simulation than training: evaluation.physics_refine."""
import numpy as np
import pytest

from conftest import mocap
from core.envs.config import EnvConfig, RewardConfig
from core.envs.imitation import ImitationEnv
from core.evaluate import evaluate_policy, refined_humanoid
from core.training import build_problem, resolve


def _job(**evaluation):
    return resolve({"clip": str(mocap("cmu/amc/05_06.amc")), "asf": str(mocap("cmu/asf/08.asf")),
                    "env": {"num_envs": 1, "num_threads": 1}, **({"evaluation": evaluation} if evaluation else {})})


class StandStill:
    """The reference's next pose as PD targets (action 0) and no residual force: it falls."""

    def __init__(self, env):
        self.act_dim = env.act_dim

    def check_fits(self, env, where):
        return self

    def __call__(self, obs):
        return np.zeros((np.atleast_2d(obs).shape[0], self.act_dim))


def test_refined_humanoid_steps_finer_on_a_harder_floor_and_leaves_the_original(problem):
    hum, ref = problem
    assert refined_humanoid(hum, 1) is hum
    fine = refined_humanoid(hum, 2)
    floor = hum.model.geom("floor").id
    assert fine.model.opt.timestep == pytest.approx(hum.model.opt.timestep / 2)
    assert fine.model.geom_solref[floor, 0] == pytest.approx(hum.model.geom_solref[floor, 0] / 2)
    assert fine.model.geom_solref[floor, 1] == hum.model.geom_solref[floor, 1]  # damping ratio: unchanged
    assert hum.model.opt.timestep == pytest.approx(1 / 450)  # the original is untouched
    coarse_env, fine_env = (ImitationEnv(h, ref, EnvConfig(num_envs=1, num_threads=1), RewardConfig(), seed=0)
                            for h in (hum, fine))
    assert fine_env.substeps == 2 * coarse_env.substeps  # the policy still acts at 30 Hz


def test_a_fall_sinks_into_the_floor_less_in_the_refined_physics():
    """The body hits the floor at speed: at 300 Hz the first step in contact finds it deep
    already, and stopping it takes steps; twice as fine, on a floor twice as hard, half as deep."""
    depth = {}
    for refine in (1, 2):
        job = _job(physics_refine=refine)
        _, hum, ref = build_problem(job)
        env = ImitationEnv(hum, ref, job.env, job.reward, seed=0)
        _, metrics = evaluate_policy(job, hum, ref, StandStill(env))
        depth[refine] = metrics["ground_penetration_mm"]
        assert metrics["fall_frame"] is not None
    assert depth[1] > 3.0, depth  # the coarse physics' landing is deep (4.8 mm here)
    assert depth[2] < 0.5 * depth[1], depth  # (0.9 mm)
