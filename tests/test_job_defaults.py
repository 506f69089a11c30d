"""New imitation jobs get the settings measured best per minute; saved jobs keep theirs."""
import json
import os

import numpy as np
import pytest

from core.config_util import ConfigError
from core.mocap.synthetic import write_walk_bvh
from core.training import build_problem, make_env, read_config_file, resolve


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    return write_walk_bvh(str(tmp_path_factory.mktemp("walk") / "walk.bvh"), frames=40)


def _floor_timeconst(model):
    return float(model.geom_solref[model.geom("floor").id][0])


def read_back(saved, tmp_path):
    """A job config dict written as a job folder's config.json and read back as a saved job."""
    (tmp_path / "config.json").write_text(json.dumps(saved))
    return read_config_file(str(tmp_path / "config.json"))


def test_a_new_job_simulates_at_300_hz_with_10_steps_per_action_on_a_stiffer_floor_that_decides(walk):
    job = resolve({"clip": walk})
    assert job.humanoid.timestep_s == pytest.approx(1 / 300)
    assert job.env.max_tracking_error_m == 0.3 and job.ppo.log_std == -1.6
    assert job.ppo.target_kl == 0.02 and job.ppo.policy_lr == 3e-4  # the rate follows the update's KL
    env = make_env(job, *build_problem(job)[1:], num_envs=1)
    assert env.model.opt.timestep == pytest.approx(1 / 300) and env.substeps == 10
    assert _floor_timeconst(env.model) == pytest.approx(0.007)
    assert env.model.geom_priority[env.model.geom("floor").id] == 1  # the floor's contact, not a mix
    assert job.env.canonical_tilt


def test_a_job_saved_before_the_floor_decided_keeps_its_mixed_contact_and_signed_tilt(walk, tmp_path):
    saved = resolve({"clip": walk}).to_dict()
    saved["humanoid"]["floor_timeconst_s"] = 0.01
    del saved["humanoid"]["floor_decides_contact"], saved["env"]["canonical_tilt"]  # not in its version yet
    job = read_back(saved, tmp_path)
    assert not job.env.canonical_tilt
    env = make_env(job, *build_problem(job)[1:], num_envs=1)
    assert _floor_timeconst(env.model) == pytest.approx(0.01) and env.model.geom_priority[env.model.geom("floor").id] == 0


def test_a_job_saved_with_a_fixed_learning_rate_keeps_it_and_a_users_rate_wins(walk, tmp_path):
    saved = resolve({"clip": walk}).to_dict()
    saved["ppo"].update(policy_lr=1e-4, target_kl=None)  # as jobs before session 19 were saved
    job = read_back(saved, tmp_path)
    assert job.ppo.policy_lr == 1e-4 and job.ppo.target_kl is None
    mine = resolve({"clip": walk, "ppo": {"policy_lr": 5e-5, "target_kl": None}})
    assert mine.ppo.policy_lr == 5e-5 and mine.ppo.target_kl is None
    assert resolve({"clip": walk, "ppo_preset": "paper"}).ppo.target_kl is None


def test_a_saved_job_keeps_the_papers_450_hz(walk, tmp_path):
    """A job saved before the default changed spells its timestep out: it resumes at 450 Hz."""
    saved = resolve({"clip": walk}).to_dict()
    saved["humanoid"]["timestep_s"] = 1 / 450
    del saved["humanoid"]["floor_timeconst_s"], saved["humanoid"]["floor_decides_contact"]  # not in its version yet
    job = read_back(saved, tmp_path)
    env = make_env(job, *build_problem(job)[1:], num_envs=1)
    assert env.model.opt.timestep == pytest.approx(1 / 450) and env.substeps == 15
    assert _floor_timeconst(env.model) == pytest.approx(0.02)  # MuJoCo's, as it trained
    # and a user's own setting wins over the default
    assert resolve({"clip": walk, "humanoid": {"timestep_s": 0.002}}).humanoid.timestep_s == 0.002


def test_new_jobs_evaluate_twice_as_fine_saved_ones_as_they_trained_and_bad_values_are_refused(walk, tmp_path):
    from core.config_util import ConfigError

    job = resolve({"clip": walk})
    assert job.evaluation.physics_refine == 2
    saved = job.to_dict()
    del saved["evaluation"]["physics_refine"]  # a job saved before the setting
    assert read_back(saved, tmp_path).evaluation.physics_refine == 1
    assert resolve({"clip": walk, "evaluation": {"physics_refine": 1}}).evaluation.physics_refine == 1
    for bad in (0, 9, 1.5, "2"):
        with pytest.raises(ConfigError, match="physics_refine"):
            resolve({"clip": walk, "evaluation": {"physics_refine": bad}})


def test_new_jobs_cap_the_residual_lift_on_stronger_legs_saved_and_explicit_ones_do_not(walk, tmp_path):
    job = resolve({"clip": walk})
    assert job.env.residual_max_lift == 0.2 and job.humanoid.torque_scale == 1.5
    env = make_env(job, *build_problem(job)[1:], num_envs=1)
    assert env.residual.max_lift == pytest.approx(0.2 * env.humanoid.mass_kg * 9.81)
    paper = build_problem(resolve({"clip": walk, "humanoid": {"torque_scale": 1.0}}))[1].model
    np.testing.assert_allclose(env.model.actuator_forcerange, 1.5 * paper.actuator_forcerange)
    saved = job.to_dict()
    del saved["env"]["residual_max_lift"], saved["humanoid"]["torque_scale"]  # a job saved before the settings
    old = read_back(saved, tmp_path)
    assert old.env.residual_max_lift is None and old.humanoid.torque_scale == 1.0
    assert resolve({"clip": walk, "env": {"residual_mode": "explicit"}}).env.residual_max_lift is None
    assert resolve({"clip": walk, "env": {"residual_max_lift": None}}).env.residual_max_lift is None  # off by choice


def test_a_run_job_caps_the_push_and_weighs_the_feet_under_its_own_settings(walk, tmp_path):
    general = resolve({"clip": walk})
    assert general.env.residual_max_push is None and general.reward.w_foot_vel == 0.0
    job = resolve({"clip": walk, "motion": "run"})
    assert job.env.residual_max_push == 0.1 and job.reward.w_foot_vel == 0.2
    assert job.env.residual_max_lift == 0.2 and job.reward.w_residual_max == 0.45  # the other defaults stay
    env = make_env(job, *build_problem(job)[1:], num_envs=1)
    assert env.residual.max_push == pytest.approx(0.1 * env.humanoid.mass_kg * 9.81)
    own = resolve({"clip": walk, "motion": "run", "env": {"residual_max_push": 0.15},
                   "reward": {"w_foot_vel": 0.0}})
    assert own.env.residual_max_push == 0.15 and own.reward.w_foot_vel == 0.0  # the job's own settings win
    # the job folder spells the settings out; read back, the job is the same one
    saved = read_back(job.to_dict(), tmp_path)
    assert saved.env.residual_max_push == 0.1 and saved.reward.w_foot_vel == 0.2
    assert saved.identity() == job.identity()
    with pytest.raises(ConfigError, match="motion: unknown kind of motion 'ballet'.*general, run"):
        resolve({"clip": walk, "motion": "ballet"})
    with pytest.raises(ConfigError, match="needs env.residual_mode 'implicit', not 'explicit'"):
        resolve({"clip": walk, "motion": "run", "env": {"residual_mode": "explicit"}})
    assert resolve({"clip": walk, "motion": "general", "env": {"residual_mode": "explicit"}}).env.residual_max_push is None
    from rfc_blender import jobs  # the panel's and batch.py's config
    assert resolve(jobs.job_config(walk, motion="run", iterations=1)).env.residual_max_push == 0.1


def test_new_jobs_cap_the_solver_at_20_iterations_saved_ones_keep_100_and_a_users_cap_wins(walk, tmp_path):
    job = resolve({"clip": walk})
    assert job.humanoid.solver_iterations == 20
    assert make_env(job, *build_problem(job)[1:], num_envs=1).model.opt.iterations == 20
    saved = job.to_dict()
    assert saved["humanoid"]["solver_iterations"] == 20  # spelled out: a resumed job keeps its physics
    del saved["humanoid"]["solver_iterations"]  # a job saved before the setting (session 29)
    old = read_back(saved, tmp_path)
    assert make_env(old, *build_problem(old)[1:], num_envs=1).model.opt.iterations == 100
    assert resolve({"clip": walk, "humanoid": {"solver_iterations": 50}}).humanoid.solver_iterations == 50


def test_new_jobs_solve_contacts_with_pgs_saved_ones_keep_newton_and_a_users_solver_wins(walk, tmp_path):
    import mujoco

    job = resolve({"clip": walk})
    assert job.humanoid.solver == "pgs"
    assert make_env(job, *build_problem(job)[1:], num_envs=1).model.opt.solver == mujoco.mjtSolver.mjSOL_PGS
    saved = job.to_dict()
    assert saved["humanoid"]["solver"] == "pgs"  # spelled out: the job resumes on the solver it trained with
    del saved["humanoid"]["solver"]  # a job saved before the setting (session 22)
    old = read_back(saved, tmp_path)
    assert old.humanoid.solver == "newton"
    assert make_env(old, *build_problem(old)[1:], num_envs=1).model.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    assert resolve({"clip": walk, "humanoid": {"solver": "newton"}}).humanoid.solver == "newton"


def test_new_jobs_level_only_a_foot_whose_roll_wanders_saved_ones_keep_the_files_roll(tmp_path):
    """humanoid.level_feet "auto" for new jobs: on the demo's 05_06 the right foot is levelled
    (its roll wanders where it stands) and the left is not; a job saved before the setting
    builds both feet as the file rolls them, and a user's choice wins."""
    from core.commands.demo import DEMO_AMC, DEMO_ASF, EXAMPLES

    ballet = {"clip": os.path.join(EXAMPLES, DEMO_AMC), "asf": os.path.join(EXAMPLES, DEMO_ASF)}
    job = resolve(ballet)
    assert job.humanoid.level_feet == "auto"
    assert [p.name for p in build_problem(job)[1].plan if p.level_sole] == ["rfoot"]
    saved = job.to_dict()
    assert saved["humanoid"]["level_feet"] == "auto"  # spelled out: a resumed job keeps its feet
    del saved["humanoid"]["level_feet"]  # a job saved before the setting (session 30)
    old = read_back(saved, tmp_path)
    assert old.humanoid.level_feet is False and not any(p.level_sole for p in build_problem(old)[1].plan)
    assert resolve({**ballet, "humanoid": {"level_feet": True}}).humanoid.level_feet is True


def test_a_new_job_on_a_clip_that_runs_gets_the_run_settings_and_any_other_clip_none(walk, tmp_path):
    """"motion": "auto" (the default): a clip whose root runs (faster than 2.2 m/s averaged
    over a second) at least half the time gets MOTION_SETTINGS["run"]; a walk, an explicit
    job, a clip that cannot be read here and a saved job without the key get nothing; a
    kind named by the user wins."""
    from conftest import mocap
    from core.motion_kind import RUN_SHARE, running_share
    from core.mocap import load

    fast = write_walk_bvh(str(tmp_path / "fast.bvh"), frames=60, speed_m_s=3.0)
    assert running_share(load(fast)) == 1.0 and running_share(load(walk)) == 0.0
    run = resolve({"clip": fast})
    assert (run.env.residual_max_push, run.reward.w_foot_vel) == (0.1, 0.2)
    for raw in ({"clip": walk}, {"clip": fast, "motion": "general"},
                {"clip": fast, "env": {"residual_mode": "explicit"}}, {"clip": str(tmp_path / "absent.bvh")}):
        assert resolve(raw).env.residual_max_push is None, raw
    saved = resolve({"clip": fast, "motion": "general"}).to_dict()
    assert "motion" not in saved  # the config.json spells out what it resolved to
    del saved["env"]["residual_max_push"], saved["reward"]["w_foot_vel"]  # as a job saved before both settings
    old = read_back(saved, tmp_path)
    assert old.env.residual_max_push is None and old.reward.w_foot_vel == resolve({"clip": walk}).reward.w_foot_vel
    # real takes: the CMU runs run throughout, the walk into a jog (38_03) a third of the time
    assert running_share(load(mocap("cmu_locomotion/35_17.bvh"))) == 1.0
    assert 0.2 < running_share(load(mocap("cmu_locomotion/38_03.bvh"))) < RUN_SHARE
    with pytest.raises(ConfigError, match="motion: unknown kind of motion 'ballet'; choose one of auto, general, run"):
        resolve({"clip": walk, "motion": "ballet"})
