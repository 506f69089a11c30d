"""Issue 13's engine pieces: the metrics by hand, the tracking-error end of an episode, the
feedback base and its fading, and the evaluations a job makes of itself (evals.jsonl, best.pt)."""
import json

import numpy as np
import pytest

from core.config_util import ConfigError
from core.envs.config import EnvConfig, RewardConfig
from core.envs.feedback import root_feedback, rotation_vector
from core.envs.imitation import ImitationEnv
from core.evaluate import (corner_slip, foot_geoms, foot_skating, frame_errors, metrics_of, play_reference,
                           root_relative_mpjpe_mm)
from core.rotations import axis_angle_matrix, matrix_to_quat, quat_mul
from core.jobs import Budget, load_policy, policy_file, run_training
from core.jobs.evals import EvalLog, quality_key, read_evals
from core.ppo import ppo_config
from toy_env import TOY_PPO, PointMassEnv


def make(problem, **kw):
    hum, ref = problem
    kw = {"num_envs": 2, "num_threads": 1, "init_noise": 0.0, **kw}
    return ImitationEnv(hum, ref, EnvConfig(**kw), RewardConfig(), seed=0)


# ---- metrics --------------------------------------------------------------------------
def test_root_relative_mpjpe_ignores_drift_world_mpjpe_does_not():
    ref = np.zeros((4, 3, 3))
    ref[:, 1, 0] = 0.5  # a body half a metre in front of the root
    sim = ref + np.array([1.0, 0, 0])  # the whole body 1 m off
    assert root_relative_mpjpe_mm(sim, ref) == pytest.approx(0.0)
    assert frame_errors(sim, ref) == pytest.approx(np.ones(4))
    sim[:, 1, 0] += 0.3  # one body of three 0.3 m further
    assert root_relative_mpjpe_mm(sim, ref) == pytest.approx(100.0)


def _record(body_pos, fall=None):
    f = body_pos.shape[0]
    return {"body_pos": body_pos, "residual_force": np.zeros((f, 1, 3)), "fall_frame": fall,
            "foot_contact": np.zeros((f, 1), bool), "foot_index": np.array([0]), "penetration": np.zeros(f)}


class _Ref:
    def __init__(self, body_pos):
        self.body_pos, self.fps, self.frames = body_pos, 30.0, body_pos.shape[0]


def test_success_needs_the_whole_clip_no_fall_and_no_frame_off_by_03_m():
    ref = np.zeros((10, 2, 3))
    ok = metrics_of(_record(ref + 0.1), _Ref(ref), 60.0)
    assert ok["success"] and ok["frames_tracked"] == 10 and ok["off_track_frame"] is None
    drift = ref.copy()
    drift[6:, :, 0] = 0.4  # stays up but wanders 0.4 m off from frame 6
    off = metrics_of(_record(drift), _Ref(ref), 60.0)
    assert not off["success"] and off["off_track_frame"] == 6 and off["frames_tracked"] == 6
    fell = metrics_of(_record(ref[:5], fall=4), _Ref(ref), 60.0)
    assert not fell["success"] and fell["frames_tracked"] == 4


def test_quality_key_orders_success_frames_then_error_and_residual_force():
    base = {"success": True, "frames_tracked": 100, "mpjpe_mm": 50.0, "residual_force_body_weight_ratio": 0.10}
    assert quality_key(base) > quality_key({**base, "success": False})
    assert quality_key({**base, "success": False, "frames_tracked": 90}) < quality_key(
        {**base, "success": False, "frames_tracked": 95, "mpjpe_mm": 200.0})
    # 10 % of body weight less residual force is worth 40 mm of MPJPE.
    assert quality_key({**base, "mpjpe_mm": 89.0, "residual_force_body_weight_ratio": 0.0}) > quality_key(base)
    assert quality_key({**base, "mpjpe_mm": 91.0, "residual_force_body_weight_ratio": 0.0}) < quality_key(base)


def test_the_reference_played_through_the_recorder_gives_contacts_heights_and_its_skating(problem):
    hum, ref = problem
    played = play_reference(make(problem, num_envs=1), ref, start=3, frames=40)
    heights, down = played["foot_height"], played["foot_contact"]
    assert heights.shape == down.shape == (40, 2)
    # a foot touches the floor (a MuJoCo contact) only when its lowest shape is at or below it
    assert down.any() and (heights[down] <= 1e-6).all()
    assert (heights[~down] > -1e-6).all()
    # its skating is the horizontal speed of the foot bodies over the frame pairs both down
    feet = played["foot_index"]
    assert np.allclose(played["body_pos"][:, feet], ref.body_pos[3:43, feet])
    pairs = down[1:] & down[:-1]
    speeds = np.linalg.norm(np.diff(ref.body_pos[3:43, feet, :2], axis=0), axis=2) * ref.fps
    assert foot_skating(played, ref.fps) == pytest.approx(speeds[pairs].mean())


def test_corner_slip_is_zero_for_a_foot_pivoting_on_its_corner_and_the_speed_of_one_that_slides(problem):
    import mujoco

    hum, ref = problem
    model, data = hum.model, mujoco.MjData(hum.model)
    feet = [k for k, p in enumerate(hum.plan) if p.role == "foot"]
    geoms = foot_geoms(model, [int(hum.body_ids[k]) for k in feet])
    q0 = ref.qpos[40].copy()
    data.qpos[:] = q0
    mujoco.mj_kinematics(model, data)
    box = int(geoms[0][0])
    size, centre, rot = model.geom_size[box], data.geom_xpos[box].copy(), data.geom_xmat[box].reshape(3, 3)
    corners = centre + (np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * size) @ rot.T
    pivot = corners[corners[:, 2].argmin()]
    # the whole body turned 0.3 rad about the vertical through the first foot's lowest corner
    turn = axis_angle_matrix([0.0, 0.0, 1.0], 0.3)
    q1 = q0.copy()
    q1[:3] = pivot + turn @ (q0[:3] - pivot)
    q1[3:7] = quat_mul(matrix_to_quat(turn), q0[3:7])
    slid = q0.copy()
    slid[0] += 0.01  # one frame later, 1 cm along x: 0.3 m/s at 30 Hz
    pivoting = corner_slip(model, np.stack([q0, q1]), geoms, 30.0)
    assert pivoting.shape == (1, 2) and pivoting[0, 0] < 1e-9
    ankle = np.linalg.norm((q1[:3] - q0[:3])[:2])  # the root swings round the pivot; so does the ankle
    assert ankle > 0.01 and pivoting[0, 1] > 0.1
    assert corner_slip(model, np.stack([q0, slid]), geoms, 30.0) == pytest.approx(np.full((1, 2), 0.3))


# ---- the tracking-error end of an episode ---------------------------------------------
def test_far_from_the_reference_ends_the_episode_as_a_fall(problem):
    env = make(problem, max_tracking_error_m=0.3)
    env.reset(seed=0)
    push = np.zeros((2, env.act_dim))
    push[0, env.nh + 0] = 3.0  # env 0 pushed sideways at 3 body weights, env 1 left alone
    ended = None
    for k in range(20):
        _, _, done, info = env.step(push)
        assert not info["off_track"][1]
        if done[0]:
            ended = k
            assert info["off_track"][0] and info["fell"][0] and not info["truncated"][0]
            break
    assert ended is not None and ended < 15
    # The same push without the bound: no episode end for it that early.
    env = make(problem)
    env.reset(seed=0)
    for _ in range(ended + 1):
        _, _, done, info = env.step(push)
        assert not info["off_track"].any()


# ---- the feedback base ----------------------------------------------------------------
def test_rotation_vector_by_hand():
    half = 0.3
    q = np.array([[np.cos(half), 0, np.sin(half), 0], [-np.cos(half), 0, -np.sin(half), 0], [1.0, 0, 0, 0]])
    assert rotation_vector(q) == pytest.approx(np.array([[0, 0.6, 0], [0, 0.6, 0], [0, 0, 0]]))


def test_feedback_is_zero_on_target_and_pulls_toward_it():
    qpos = np.array([[0.0, 0, 1.0, 1, 0, 0, 0]])
    qvel = np.zeros((1, 6))
    inertia = np.array([[60.0, 60, 60, 8, 8, 3]])
    f, t = root_feedback(qpos, qvel, qpos, qvel, inertia, 1.0)
    assert np.abs(f).max() == 0 and np.abs(t).max() == 0
    target = qpos.copy()
    target[0, 0] = 0.1  # 10 cm ahead
    target[0, 3:7] = [np.cos(0.05), 0, 0, np.sin(0.05)]  # 0.1 rad about z
    f, t = root_feedback(qpos, qvel, target, qvel, inertia, 1.0)
    w2 = (2 * np.pi) ** 2
    assert f[0] == pytest.approx([60 * w2 * 0.1, 0, 0])
    assert t[0] == pytest.approx([0, 0, 3 * w2 * 0.1], rel=1e-3)
    moving = qvel.copy()
    moving[0, 0] = 1.0  # already moving toward it at 1 m/s: damped
    assert root_feedback(qpos, moving, target, qvel, inertia, 1.0)[0][0, 0] < f[0, 0]
    far = target.copy()
    far[0, 0] = 10.0  # capped at 1.5 body weights
    assert np.linalg.norm(root_feedback(qpos, qvel, far, qvel, inertia, 1.0)[0]) == pytest.approx(60 * 9.81 * 1.5)


def test_feedback_base_holds_the_body_on_the_clip_and_fades(problem):
    def run(steps, push=0.0, **kw):
        """Mean body error to the reference (m) after `steps` from frame 0 with a sideways
        residual push of `push` body weights (the policy's own residual action)."""
        env = make(problem, residual_mode="implicit", **kw)
        env.auto_reset = False  # a pushed body that falls stays fallen: its error is what counts
        env.reset(seed=0)
        for i in range(2):
            env.reset_at(i, 0, noise=False)
        action = np.zeros((2, env.act_dim))
        action[:, env.nh + 1] = push
        for _ in range(steps):
            _, _, _, info = env.step(action)
        error = np.linalg.norm(env._gather()["xpos"][0] - env._ref_now()["body_pos"][0], axis=1).mean()
        return error, info, env

    free, _, _ = run(20, push=0.3)
    held, _, env = run(20, push=0.3, feedback_base_hz=1.0, feedback_fade_steps=10_000)
    assert held < 0.5 * free and free > 0.3, (held, free)
    assert env.feedback_weight() == pytest.approx(1 - 20 / 10_000)
    env.load_state_dict({"steps_taken": 10_000})
    assert env.feedback_weight() == 0.0 and env.state_dict()["steps_taken"] == 10_000
    # With no push, what the base pushes is the residual force (it counts as such)...
    assert run(10, feedback_base_hz=1.0)[1]["residual_force"][0] > 1.0
    assert run(10)[1]["residual_force"][0] == 0.0
    # ... and once faded there is none.
    assert run(2, feedback_base_hz=1.0, feedback_fade_steps=1)[1]["residual_force"][0] == 0.0
    assert make(problem, feedback_base_hz=2.0, residual_mode="off").feedback_weight() == 0.0


# ---- evaluations while training -------------------------------------------------------
def _fake_metrics(success, frames, mpjpe, residual=0.0):
    return {"success": success, "frames_tracked": frames, "frames": frames, "mpjpe_mm": mpjpe,
            "residual_force_body_weight_ratio": residual}


def test_evaluations_keep_the_best_policy_and_resume_cleanly(tmp_path):
    """A scripted quality per evaluation (the toy env has no clip): best.pt follows it."""
    script = iter([_fake_metrics(False, 10, 300), _fake_metrics(True, 50, 80), _fake_metrics(True, 50, 120),
                   _fake_metrics(True, 50, 70), _fake_metrics(True, 50, 75)])
    cfg = ppo_config("fast", **TOY_PPO)
    run_training(PointMassEnv, cfg, Budget(iterations=3), tmp_path, evaluate=lambda policy: next(script),
                 eval_interval_s=0.0)
    evals = read_evals(tmp_path)
    # Interval 0: after the first and the last iteration only.
    assert [(e["iteration"], e["best"]) for e in evals] == [(1, True), (3, True)]
    assert json.loads((tmp_path / "best.json").read_text())["iteration"] == 3
    assert policy_file(tmp_path) == (tmp_path / "best.pt", "best")
    assert policy_file(tmp_path, "last") == (tmp_path / "policy.pt", "last")
    assert load_policy(tmp_path / "best.pt")(np.zeros(4)).shape == (2,)
    run_training(PointMassEnv, cfg, Budget(iterations=5), tmp_path, resume=True, evaluate=lambda policy: next(script),
                 eval_interval_s=0.0)
    evals = read_evals(tmp_path)
    assert [(e["iteration"], e["best"], e["mpjpe_mm"]) for e in evals] == [(1, True, 300), (3, True, 80),
                                                                            (5, False, 120)]
    assert json.loads((tmp_path / "best.json").read_text())["iteration"] == 3


def test_max_minutes_moves_the_minutes_limit_until_the_job_succeeds():
    b = Budget(minutes=3, max_minutes=7.5)
    assert not b.reached(10, 1000, 200.0, succeeded=False) and b.reached(10, 1000, 200.0, succeeded=True)
    assert not b.reached(10, 1000, 449.0, succeeded=False) and b.reached(10, 1000, 450.0, succeeded=False)
    assert b.eta_s(10, 1000, 200.0, succeeded=False) == pytest.approx(250.0)
    assert b.eta_s(10, 1000, 200.0) == 0.0
    assert b.eta_s(10, 1000, 100.0, succeeded=False) == pytest.approx(80.0)  # to `minutes` first
    assert Budget(minutes=3).reached(10, 1000, 200.0, succeeded=False)  # no max_minutes: no overtime
    for bad in ({"iterations": 5, "max_minutes": 2.0}, {"minutes": 3.0, "max_minutes": 2.0}):
        with pytest.raises(ConfigError, match="max_minutes"):
            Budget(**bad)


def test_a_job_that_has_not_played_its_clip_whole_trains_on_until_it_does_or_max_minutes(tmp_path):
    """A scripted evaluation (the toy env has no clip): unsuccessful until its fourth."""
    cfg = ppo_config("fast", **TOY_PPO)
    scripted = iter([_fake_metrics(False, 10, 300)] * 3 + [_fake_metrics(True, 50, 80)] * 100)
    res = run_training(PointMassEnv, cfg, Budget(minutes=0.001, max_minutes=1.0), tmp_path / "plays",
                       evaluate=lambda policy: next(scripted), eval_interval_s=0.0)
    evals = read_evals(tmp_path / "plays")
    # interval 0: the first iteration, then in overtime at every iteration until the success
    assert [e["success"] for e in evals] == [False, False, False, True]
    assert evals[-1]["iteration"] == res.iteration and res.state == "done" and res.elapsed_s < 60
    assert res.elapsed_s >= 0.06 and evals[-2]["wall_s"] >= 0.06
    never = run_training(PointMassEnv, cfg, Budget(minutes=0.001, max_minutes=0.004), tmp_path / "never",
                         evaluate=lambda policy: _fake_metrics(False, 10, 300), eval_interval_s=0.0)
    assert never.state == "done" and never.elapsed_s >= 0.24
    assert read_evals(tmp_path / "never")[-1]["iteration"] == never.iteration  # the last iteration's evaluation
    # without evaluations nothing says it played: no overtime
    plain = run_training(PointMassEnv, cfg, Budget(minutes=0.001, max_minutes=1.0), tmp_path / "plain")
    assert plain.state == "done" and plain.elapsed_s < 0.24


def test_eval_log_timing(tmp_path):
    log = EvalLog(tmp_path, evaluate=None, interval_s=30.0)
    assert log.due(1.0)  # nothing evaluated yet: the first iteration
    log.last_wall_s = 1.0
    assert not log.due(20.0) and log.due(31.5) and log.due(2.0, final=True)
    assert not log.due(20.0, overtime=True), "in overtime, still every interval_s"
    log.interval_s = 0.0
    assert not log.due(20.0) and log.due(20.0, overtime=True), "interval 0: every iteration of overtime"


# ---- adaptive starts ------------------------------------------------------------------
def test_adaptive_starts_come_before_where_episodes_fail(problem):
    env = make(problem, adaptive_start=1.0, adaptive_start_lead_s=0.5)
    env.reset(seed=0)
    assert env.failures.sum() == 0  # nothing failed yet: uniform
    env.t[:] = 100
    env._count_failures(np.array([True, False]))
    assert env.failures[100] == 1.0 and env.failures.sum() == 1.0
    assert {env._start_frame() for _ in range(20)} == {85}  # 0.5 s = 15 frames before
    env._count_failures(np.array([True, True]))
    fade = 1 - 1 / 500  # each new failure fades the older ones
    assert env.failures[100] == pytest.approx((fade + 1) * fade + 1)
    restored = make(problem, adaptive_start=1.0)
    restored.load_state_dict(env.state_dict())
    assert np.array_equal(restored.failures, env.failures)
    half = make(problem, adaptive_start=0.5)
    half.load_state_dict(env.state_dict())
    starts = [half._start_frame() for _ in range(200)]
    assert 60 < starts.count(85) < 140  # about half adaptive, the rest uniform
    plain = make(problem)
    plain.t[:] = 100
    plain._count_failures(np.array([True, True]))
    assert plain.failures.sum() == 0


# ---- the residual curriculum ------------------------------------------------------------
class _ControlledPointMass(PointMassEnv):
    """The toy env, noting the residual weight the learner sets before each iteration's sampling."""
    seen = []

    def set_controls(self, residual_weight=None):
        self.seen.append(residual_weight)


def test_the_residual_weight_rises_while_the_clip_plays_on_too_much_force_falls_otherwise_and_resumes(tmp_path):
    from core.jobs.curriculum import ResidualCurriculum

    # played whole on 30 % of body weight, twice; a fall; 30 % again; played whole on 10 %; a fall
    script = iter([_fake_metrics(True, 50, 80, 0.3), _fake_metrics(True, 50, 70, 0.3), _fake_metrics(False, 20, 200),
                   _fake_metrics(True, 50, 75, 0.3), _fake_metrics(True, 50, 90, 0.1), _fake_metrics(False, 30, 160)])
    cfg = ppo_config("fast", **TOY_PPO)

    def curriculum():
        return ResidualCurriculum(low=0.15, high=0.3, step=0.1, target=0.15)

    _ControlledPointMass.seen = []
    run_training(_ControlledPointMass, cfg, Budget(iterations=4), tmp_path, evaluate=lambda policy: next(script),
                 eval_interval_s=1e-9, curriculum=curriculum())
    # iteration 1 samples at the start; then +0.1, +0.1 (capped at 0.3), the fall -0.1
    assert _ControlledPointMass.seen == pytest.approx([0.15, 0.25, 0.3, 0.2])
    assert [e["residual_weight"] for e in read_evals(tmp_path)] == pytest.approx([0.15, 0.25, 0.3, 0.2])
    _ControlledPointMass.seen = []
    resumed = curriculum()
    run_training(_ControlledPointMass, cfg, Budget(iterations=6), tmp_path, resume=True,
                 evaluate=lambda policy: next(script), eval_interval_s=1e-9, curriculum=resumed)
    # the resume replays evals.jsonl (the 4th evaluation leaned on 30 %: 0.3); then 10 %, under
    # the target, brings it down, and so does the fall, never below the reward's own weight
    assert _ControlledPointMass.seen == pytest.approx([0.3, 0.2])
    assert resumed.weight == pytest.approx(0.15)
    with pytest.raises(ValueError, match="needs `evaluate`"):
        run_training(_ControlledPointMass, cfg, Budget(iterations=1), tmp_path / "b", curriculum=curriculum())


class _ActionSpread(PointMassEnv):
    """The toy env, noting the spread of the actions it is given at each step."""
    spreads = []

    def step(self, actions):
        self.spreads.append(float(np.std(actions)))
        return super().step(actions)


def test_the_policy_explores_widely_until_an_evaluation_plays_the_clip_whole_then_as_played(tmp_path):
    from core.jobs.curriculum import ResidualCurriculum

    # fell, played whole, fell: the switch is for good
    script = iter([_fake_metrics(False, 20, 200), _fake_metrics(True, 50, 80, 0.3), _fake_metrics(False, 20, 200),
                   _fake_metrics(False, 20, 200)])
    cfg = ppo_config("fast", **{**TOY_PPO, "log_std": 0.5})

    def curriculum():
        return ResidualCurriculum(low=0.15, high=0.15, step=0.05, played_log_std=[-3.0, -3.0])

    _ActionSpread.spreads = []
    run_training(_ActionSpread, cfg, Budget(iterations=3), tmp_path, evaluate=lambda policy: next(script),
                 eval_interval_s=1e-9, curriculum=curriculum())
    per_iteration = np.array(_ActionSpread.spreads).reshape(3, -1).mean(axis=1)
    assert per_iteration[0] > 1.0 and per_iteration[1] > 1.0  # std e^0.5 = 1.65 until the second evaluation
    assert per_iteration[2] < 0.2 * per_iteration[0]  # then e^-3 = 0.05 (and the policy's own spread)
    assert load_policy(tmp_path / "policy.pt").meta["log_std"] == pytest.approx([-3.0, -3.0])
    _ActionSpread.spreads = []
    resumed = curriculum()
    run_training(_ActionSpread, cfg, Budget(iterations=4), tmp_path, resume=True,
                 evaluate=lambda policy: next(script), eval_interval_s=1e-9, curriculum=resumed)
    assert resumed.played and np.mean(_ActionSpread.spreads) < 0.2 * per_iteration[0]
    assert ResidualCurriculum.of_reward(RewardConfig(w_residual=0.15), played_log_std=[-1.6, -1.0]) == \
        ResidualCurriculum(low=0.15, high=0.15, step=0.05, target=0.15, weight=0.15, played_log_std=[-1.6, -1.0])


def test_a_residual_curriculum_is_a_reward_setting_that_needs_evaluations(tmp_path):
    from core.config_util import ConfigError
    from core.envs.config import reward_config
    from core.jobs.curriculum import ResidualCurriculum
    from core.training import resolve

    assert ResidualCurriculum.of_reward(reward_config("ballet")) is None
    assert ResidualCurriculum.of_reward(reward_config("ballet", w_residual_max=0.45, residual_step=0.1)) == \
        ResidualCurriculum(low=0.15, high=0.45, step=0.1, target=0.15, weight=0.15)
    for settings, message in (({"w_residual_max": 0.1}, "must be at least reward.w_residual"),
                              ({"w_residual_max": 0.4, "w_residual_end": 0.3}, "set one"),
                              ({"w_residual_max": 0.4, "residual_step": 0.0}, "residual_step must be > 0"),
                              ({"w_residual_max": 0.4, "residual_target": 15.0}, "fraction of body weight")):
        with pytest.raises(ConfigError, match=message):
            reward_config("ballet", **settings)
    with pytest.raises(ConfigError, match="needs evaluation.interval_s > 0"):
        resolve({"clip": "x.bvh", "reward": {"w_residual_max": 0.4}, "evaluation": {"interval_s": 0}})
