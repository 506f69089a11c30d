"""The imitation environment: reward terms by hand, the physics of the three residual modes,
blow-ups that never crash, observation and action layout."""
import mujoco
import numpy as np
import pytest

from core.envs import rewards as R
from core.envs.config import EnvConfig, RewardConfig, reward_config
from core.envs.frames import heading_difference, heading_quat
from core.envs.imitation import ImitationEnv
from core.rotations import quat_mul
from core.config_util import ConfigError


def make(problem, **kw):
    hum, ref = problem
    kw.setdefault("num_envs", 2)
    kw.setdefault("num_threads", 1)
    kw.setdefault("init_noise", 0.0)
    return ImitationEnv(hum, ref, EnvConfig(**kw), RewardConfig(), seed=0)


def test_pose_term_by_hand():
    ident = np.array([1.0, 0, 0, 0])
    turn = np.array([np.cos(0.25), np.sin(0.25), 0, 0])  # 0.5 rad about x
    sim = np.stack([ident, turn, ident])[None]
    ref = np.stack([ident, ident, ident])[None]
    # The root body (index 0) is left out; one body is 0.5 rad off: exp(-2 * 0.25).
    assert R.pose_term(sim, ref, 2.0)[0] == pytest.approx(np.exp(-0.5))


def test_other_terms_by_hand():
    assert R.end_effector_term(np.array([[[0.1, 0, 0], [0, 0, 0]]]), np.zeros((1, 2, 3)), 20.0)[0] == pytest.approx(np.exp(-0.2))
    q = np.array([[1.0, 0, 0, 0]])
    assert R.root_term(np.array([1.1]), np.array([1.0]), q, q, 300.0)[0] == pytest.approx(np.exp(-3.0))
    assert R.root_velocity_term(np.array([[1.0, 0, 0]]), np.zeros((1, 3)), np.array([[0, 0, 2.0]]), np.zeros((1, 3)), 1.0)[0] \
        == pytest.approx(np.exp(-(1 + 0.4)))
    assert R.com_term(np.array([[0.1, 0, 0]]), np.zeros((1, 3)), 100.0)[0] == pytest.approx(np.exp(-1.0))
    assert R.velocity_term(np.array([[1.0, 2.0]]), np.zeros((1, 2)), 0.005)[0] == pytest.approx(np.exp(-0.025))
    assert R.residual_term(np.array([[0.5, 0.5]]), 1.0)[0] == pytest.approx(np.exp(-0.5))
    assert R.root_xy_term(np.array([[0.3, -0.4]]), np.zeros((1, 2)), 10.0)[0] == pytest.approx(np.exp(-2.5))
    assert R.heading_term(np.array([0.5]), 2.0)[0] == pytest.approx(np.exp(-0.5))
    # The heading difference wraps: +170 deg to -170 deg is a 20 deg turn, not 340.
    yaw_q = lambda a: np.array([np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)])
    assert heading_difference(yaw_q(np.deg2rad(170)), yaw_q(np.deg2rad(-170))) == pytest.approx(np.deg2rad(20))
    tilted = quat_mul(yaw_q(0.3), np.array([np.cos(0.2), np.sin(0.2), 0.0, 0.0]))  # yaw 0.3 with a roll
    assert heading_difference(yaw_q(-0.2), heading_quat(tilted)) == pytest.approx(0.5)
    # Weighted mean, zero weights drop out.
    terms = {"a": np.array([1.0]), "b": np.array([0.0]), "c": np.array([0.5])}
    assert R.combine(terms, {"a": 0.5, "b": 0.5, "c": 0.0})[0] == pytest.approx(0.5)


def test_presets_and_unknown_keys():
    assert reward_config("ballet-paper") == RewardConfig()  # the paper's weights are the dataclass defaults
    ballet = reward_config("ballet")
    assert ballet.w_root_xy == 0.1
    # ... and tells a dancer 5 cm off her mark from one on it (k 10 gave 0.98 there, 0.90 at 10 cm)
    off_5cm, off_10cm = (R.root_xy_term(np.array([[d, 0.0]]), np.zeros((1, 2)), ballet.k_root_xy)[0] for d in (0.05, 0.1))
    assert off_5cm < 0.8 and off_10cm < 0.4
    # The ballet residual regularizer still tells 200 N from 300 N (the paper's k=1 is ~0 at both):
    at_200n, at_300n = (R.residual_term(np.array([[f / 100.0, 0, 0]]), ballet.k_residual)[0] for f in (200, 300))
    assert at_200n > 0.6 and at_200n - at_300n > 0.1
    assert R.residual_term(np.array([[2.0, 0, 0]]), RewardConfig().k_residual)[0] < 0.02
    dual = reward_config("dual")
    assert (dual.w_root_xy, dual.w_heading, dual.w_residual, dual.k_residual) == (0.1, 0.1, 0.15, 0.1)
    assert RewardConfig().w_heading == 0.0  # not in the paper's reward
    acro = reward_config("acrobatics")
    assert (acro.w_pose, acro.w_vel, acro.w_ee, acro.w_com, acro.k_ee) == (0.3, 0.1, 0.45, 0.1, 5.0)
    with pytest.raises(ConfigError):
        reward_config("ballet", w_posee=1.0)
    with pytest.raises(ConfigError):
        EnvConfig(residual_mode="sideways")


def test_layout_of_observations_and_actions(problem):
    hum, _ = problem
    for mode, extra in (("off", 0), ("implicit", 6), ("explicit", 18)):
        env = make(problem, residual_mode=mode)
        obs = env.reset(seed=1)
        # humanoid state and phase, then the target (hinges, height, offset, heading)
        assert obs.shape == (2, env.obs_dim) and env.obs_dim == 1 + 4 + 32 + 3 + 3 + 32 + 1 + 32 + 1 + 3 + 2
        assert env.act_dim == 32 + extra
        obs, rew, done, info = env.step(np.zeros((2, env.act_dim)))
        assert np.isfinite(obs).all() and np.isfinite(rew).all() and (0 <= rew).all() and (rew <= 1).all()
        assert ("residual" in info["terms"]) == (mode != "off")
        assert env.substeps == 15


def test_canonical_tilt_observes_one_sign_for_one_rotation(problem):
    """q and -q are the same root orientation: with canonical_tilt the observation is the same
    for both (its tilt quaternion has w >= 0); without it, the sign of the tilt follows q's."""
    def observed_tilts(**kw):
        env = make(problem, **kw)
        env.reset(seed=1)
        env.datas[1].qpos[:] = env.datas[0].qpos
        env.datas[1].qpos[3:7] = -env.datas[0].qpos[3:7]  # env 1: env 0's state, the other sign
        env.datas[1].qvel[:] = env.datas[0].qvel
        for data in env.datas:
            mujoco.mj_forward(env.model, data)
        return env._observe(env._gather())
    plain = observed_tilts()
    assert np.allclose(plain[0, 1:5], -plain[1, 1:5]) and not np.allclose(plain[0, 1:5], plain[1, 1:5])
    canonical = observed_tilts(canonical_tilt=True)  # (the envs' targets differ: their clip frames do)
    assert np.allclose(canonical[0, :5], canonical[1, :5]) and (canonical[:, 1] >= 0).all()
    assert np.allclose(np.abs(canonical[:, 1:5]), np.abs(plain[:, 1:5]))  # the same rotation


def test_observed_target_sees_where_the_reference_is(problem):
    """observe_target: the next reference frame seen from the humanoid, so drift is visible."""
    env = make(problem, observe_target=True, num_envs=1)
    assert env.obs_dim == 1 + 4 + 32 + 3 + 3 + 32 + 1 + (32 + 1 + 3 + 2)
    env.reset(seed=0)
    frame = 100
    env.reset_at(0, frame, noise=False)
    d = env.datas[0]
    d.qpos[0] -= 1.0  # the humanoid stands 1 m behind the reference along world x
    mujoco.mj_forward(env.model, d)
    obs = env._observe(env._gather())[0]
    target = obs[-(32 + 1 + 3 + 2):]
    nxt, q = env.ref.qpos[frame + 1], d.qpos
    np.testing.assert_allclose(target[:32], nxt[7:] - q[7:], atol=1e-9)
    assert target[32] == pytest.approx(nxt[2])

    def yaw(quat):
        w, x, y, z = quat
        return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    a = yaw(q[3:7])
    world = nxt[:2] - q[:2]  # about (1, 0) plus a frame's motion
    local = [np.cos(a) * world[0] + np.sin(a) * world[1], -np.sin(a) * world[0] + np.cos(a) * world[1]]
    np.testing.assert_allclose(target[33:35], local, atol=1e-9)
    assert target[35] == pytest.approx(nxt[2] - q[2], abs=1e-9)
    dyaw = yaw(nxt[3:7]) - a
    np.testing.assert_allclose(target[36:38], [np.sin(dyaw), np.cos(dyaw)], atol=1e-9)
    # The root_xy reward term sees the metre: exp(-k |dxy|^2) with the reference of frame t.
    _, _, terms = env._reward(env._gather(), np.zeros((1, env.residual.dim)), env._gather(bodies_only=True))
    assert terms["root_xy"][0] == pytest.approx(np.exp(-10.0 * np.sum((env.ref.qpos[frame, :2] - q[:2]) ** 2)))
    assert terms["heading"][0] == pytest.approx(np.exp(-2.0 * (yaw(env.ref.qpos[frame, 3:7]) - a) ** 2))


def _root_after(env, residual):
    env.reset_at(0, 10, noise=False)
    env.reset_at(1, 10, noise=False)
    a = np.zeros((2, env.act_dim))
    a[0, env.nh:] = residual
    for _ in range(3):
        env.step(a)
    return [d.qpos.copy() for d in env.datas], [d.qvel.copy() for d in env.datas]


def test_implicit_upward_force_lifts_the_root(problem):
    env = make(problem, residual_mode="implicit")
    env.reset(seed=0)
    weight = problem[0].mass_kg * 9.81
    up = np.zeros(6)
    up[2] = 2 * weight / env.residual.scale  # twice the body weight, upwards
    (pushed, free), _ = _root_after(env, up)
    assert pushed[2] > free[2] + 0.05


def test_residual_max_lift_caps_the_upward_force_only(problem):
    """env.residual_max_lift: the applied lift is at most that share of body weight (so a
    policy cannot hover on it); pushing down and sideways are untouched, the regularizer
    still sees the whole action, and the cap needs the implicit root force."""
    env = make(problem, residual_mode="implicit", residual_max_lift=0.2)
    env.reset(seed=0)
    weight = problem[0].mass_kg * 9.81
    state = env._gather(bodies_only=True)
    a = np.zeros((2, 6))
    a[0, :3] = np.array([0.3, -0.2, 2.0]) * weight / env.residual.scale  # 2 body weights up, and sideways
    a[1, 2] = -1.5 * weight / env.residual.scale
    w = env.residual.wrenches(a, state["qpos"][:, 3:7], state["xpos"][:, :1], state["xmat"][:, :1], state["xipos"][:, :1])
    assert w["force"][0, 0, 2] == pytest.approx(0.2 * weight)
    assert np.linalg.norm(w["force"][0, 0, :2]) == pytest.approx(np.hypot(0.3, 0.2) * weight)
    assert w["force"][1, 0, 2] == pytest.approx(-1.5 * weight)
    assert w["qfrc_root"][0, 2] == pytest.approx(0.2 * weight)  # what MuJoCo gets
    free = make(problem, residual_mode="implicit")
    np.testing.assert_array_equal(env.residual.regularized(a), free.residual.regularized(a))
    up = np.zeros(6)
    up[2] = 2 * weight / env.residual.scale
    env.reset(seed=0)
    (capped, _), _ = _root_after(env, up)
    free.reset(seed=0)
    (lifted, _), _ = _root_after(free, up)
    assert lifted[2] > capped[2] + 0.03
    for bad in ({"residual_max_lift": -0.1}, {"residual_max_lift": 0.2, "residual_mode": "explicit"}):
        with pytest.raises(ConfigError, match="residual_max_lift"):
            EnvConfig(**bad)


def test_residual_max_push_caps_the_horizontal_force_and_keeps_its_direction(problem):
    """env.residual_max_push: the applied horizontal force is at most that share of body
    weight, in the direction the policy asked; the lift and a small push are untouched, the
    regularizer sees the whole action, MuJoCo gets the capped force, and the cap needs the
    implicit root force."""
    env = make(problem, residual_mode="implicit", residual_max_push=0.1)
    env.reset(seed=0)
    weight = problem[0].mass_kg * 9.81
    state = env._gather(bodies_only=True)
    a = np.zeros((2, 6))
    a[0, :3] = np.array([0.3, -0.4, 0.5]) * weight / env.residual.scale  # half a body weight sideways, and up
    a[1, :3] = np.array([0.03, 0.04, 0.0]) * weight / env.residual.scale  # 5 % of body weight: under the cap
    w = env.residual.wrenches(a, state["qpos"][:, 3:7], state["xpos"][:, :1], state["xmat"][:, :1], state["xipos"][:, :1])
    free = make(problem, residual_mode="implicit")
    free.reset(seed=0)
    asked = free.residual.wrenches(a, state["qpos"][:, 3:7], state["xpos"][:, :1], state["xmat"][:, :1],
                                   state["xipos"][:, :1])["force"]
    push = w["force"][0, 0, :2]
    assert np.linalg.norm(push) == pytest.approx(0.1 * weight)
    np.testing.assert_allclose(push / np.linalg.norm(push), asked[0, 0, :2] / np.linalg.norm(asked[0, 0, :2]))
    assert w["force"][0, 0, 2] == pytest.approx(0.5 * weight)
    np.testing.assert_allclose(w["force"][1], asked[1])
    np.testing.assert_allclose(w["qfrc_root"][0, :3], w["force"][0, 0])  # what MuJoCo gets
    np.testing.assert_array_equal(env.residual.regularized(a), free.residual.regularized(a))
    with pytest.raises(ConfigError, match="residual_max_push"):
        EnvConfig(residual_max_push=0.1, residual_mode="explicit")
    with pytest.raises(ConfigError, match="residual_max_push"):
        EnvConfig(residual_max_push=-0.1)


def test_implicit_yaw_torque_turns_the_root_unless_dropped(problem):
    def torque_and_roots(**config):
        env = make(problem, residual_mode="implicit", **config)
        env.reset(seed=0)
        twist = np.zeros(6)
        twist[3:6] = [0.2, 0.0, 0.5]  # a roll torque and a torque about the vertical
        (pushed, free), _ = _root_after(env, twist)
        state = env._gather(bodies_only=True)
        w = env.residual.wrenches(np.tile(twist, (2, 1)), state["qpos"][:, 3:7], state["xpos"][:, :1],
                                  state["xmat"][:, :1], state["xipos"][:, :1])
        return w["torque"][0, 0], pushed, free

    torque, pushed, free = torque_and_roots()
    assert abs(torque[2]) > 0.4 * problem[0].mass_kg * 9.81
    assert not np.allclose(pushed[3:7], free[3:7], atol=1e-3)
    torque, _, _ = torque_and_roots(implicit_yaw_torque=False)
    assert torque[2] == pytest.approx(0.0, abs=1e-9) and abs(torque[0]) + abs(torque[1]) > 0.1 * problem[0].mass_kg * 9.81


def test_explicit_force_off_centre_makes_the_matching_torque(problem):
    env = make(problem, residual_mode="explicit", explicit_bodies=("root",))
    env.reset(seed=0)
    env.reset_at(0, 10, noise=False)
    state = env._gather(bodies_only=True)
    a = np.zeros((2, 6))
    a[:, 0:3] = [1.0, 0.0, 0.0]        # one unit of force along the body's x
    a[:, 3:6] = [0.0, 0.0, 1.0]        # applied contact_range above the body origin
    w = env.residual.wrenches(a, state["qpos"][:, 3:7], state["xpos"][:, :1], state["xmat"][:, :1], state["xipos"][:, :1])
    xmat = state["xmat"][0, 0]
    f_world = xmat @ np.array([env.residual.scale, 0, 0])
    p_world = state["xpos"][0, 0] + xmat @ np.array([0, 0, env.config.contact_range_m])
    assert np.allclose(w["force"][0, 0], f_world)
    assert np.allclose(w["xfrc"][0, 0, 3:], np.cross(p_world - state["xipos"][0, 0], f_world))
    # And MuJoCo agrees: the same wrench by mj_applyFT gives the same generalized force.
    m, d = env.model, env.datas[0]
    qfrc = np.zeros(m.nv)
    mujoco.mj_applyFT(m, d, f_world, np.zeros(3), p_world, env.body_ids[0], qfrc)
    d2 = mujoco.MjData(m)
    d2.qpos[:] = d.qpos
    mujoco.mj_forward(m, d2)
    d2.xfrc_applied[env.body_ids[0]] = w["xfrc"][0, 0]
    jac_p, jac_r = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d2, jac_p, jac_r, d2.xipos[env.body_ids[0]], env.body_ids[0])
    assert np.allclose(jac_p.T @ w["xfrc"][0, 0, :3] + jac_r.T @ w["xfrc"][0, 0, 3:], qfrc, atol=1e-8)


def test_blow_ups_and_nan_actions_end_episodes_without_crashing(problem):
    env = make(problem, residual_mode="implicit")
    env.reset(seed=0)
    a = np.zeros((2, env.act_dim))
    a[0, env.nh:] = 1e9          # an absurd residual force blows the simulation up
    a[1, :] = np.nan             # NaN actions are treated as zero
    seen = False
    for _ in range(3):
        obs, rew, done, info = env.step(a)
        assert np.isfinite(obs).all() and np.isfinite(rew).all()
        seen |= bool(info["unstable"][0])
    assert seen and env.unstable_total >= 1
    assert not info["unstable"][1]


def test_fall_ends_the_episode(problem):
    env = make(problem, residual_mode="implicit")
    env.reset(seed=0)
    down = np.zeros((2, env.act_dim))
    down[:, env.nh + 2] = -30.0  # 3000 N downwards
    fell = False
    for _ in range(30):
        _, _, done, info = env.step(down)
        fell |= bool(info["fell"].any() and done[info["fell"]].all())
    assert fell


def test_residual_dimensions_can_explore_wider(problem):
    from core.ppo.config import ppo_config
    from core.ppo.trainer import PPO

    env = make(problem, residual_mode="implicit", residual_log_std=-1.0)
    stds = env.action_log_std(-2.3)
    assert stds == [-2.3] * env.nh + [-1.0] * 6
    ppo = PPO(env.obs_dim, env.act_dim, ppo_config("fast"), log_std=stds)
    assert np.allclose(ppo.policy.log_std.numpy(), stds)
    assert make(problem).action_log_std(-2.3) == [-2.3] * (32 + 6)


def test_residual_scale_defaults_to_body_weight_and_regularizer_uses_newtons(problem):
    env = make(problem, residual_mode="implicit")
    assert env.residual.scale == pytest.approx(problem[0].mass_kg * 9.81)
    one_unit = np.zeros((1, 6))
    one_unit[0, 2] = 1.0
    # Regularized in units of 100 N whatever the action scale.
    assert env.residual.regularized(one_unit)[0, 2] == pytest.approx(env.residual.scale / 100.0)


def test_a_residual_weight_ramp_charges_the_same_force_more_as_the_env_steps_on(problem):
    hum, ref = problem
    assert RewardConfig().residual_weight(10 ** 6) == RewardConfig().w_residual  # no ramp: constant
    rc = reward_config("ballet", w_residual_end=0.45, residual_ramp_steps=100)
    assert [rc.residual_weight(s) for s in (0, 50, 100, 10 ** 6)] == pytest.approx([0.15, 0.3, 0.45, 0.45])
    push = np.zeros((2, 32 + 6))
    push[:, 32 + 2] = 1.0  # the same upward residual force, one body weight, in both runs
    out = {}
    for steps in (0, 100):
        env = ImitationEnv(hum, ref, EnvConfig(num_envs=2, num_threads=1, init_noise=0.0), rc, seed=0)
        env.reset(seed=0)
        env.steps_taken = steps
        _, reward, _, info = env.step(push)
        out[steps] = reward, info["imitation_reward"], info["terms"]["residual"]
    # Same seed, same actions: the humanoids move alike and score alike without the residual term.
    np.testing.assert_allclose(out[0][1], out[100][1])
    imitation, residual = out[0][1], out[0][2]
    assert (residual < 0.1).all() and (imitation > 0.5).all()
    # total = (1.05 imitation + w residual) / (1.05 + w): the ballet weights sum to 1.05 without
    # it; w is the weight after the step (the first step is step 1: 0.153)
    for steps, w in ((0, 0.153), (100, 0.45)):
        np.testing.assert_allclose(out[steps][0], (1.05 * imitation + w * residual) / (1.05 + w), rtol=1e-9)
    with pytest.raises(ConfigError, match="w_residual_end"):
        reward_config("ballet", w_residual_end=-1.0)
    # The learner's curriculum (core.jobs.curriculum) sets the weight instead: 0.45 from step 0.
    env = ImitationEnv(hum, ref, EnvConfig(num_envs=2, num_threads=1, init_noise=0.0), rc, seed=0)
    env.reset(seed=0)
    env.set_controls(residual_weight=0.45)
    _, reward, _, _ = env.step(push)
    np.testing.assert_allclose(reward, out[100][0], rtol=1e-9)
    env.set_controls(residual_weight=None)  # back to the config's ramp
    assert env.residual_weight_set is None


def test_foot_velocity_term_by_hand_and_off_by_default():
    still, ref = np.zeros((1, 2, 2)), np.zeros((1, 2, 2))
    assert R.foot_velocity_term(still, ref, 1.0)[0] == pytest.approx(1.0)
    sliding = np.array([[[0.3, 0.0], [0.0, 0.4]]])  # one foot at 0.3 m/s, the other 0.4 m/s
    assert R.foot_velocity_term(sliding, ref, 2.0)[0] == pytest.approx((np.exp(-2.0 * 0.09) + np.exp(-2.0 * 0.16)) / 2)
    assert RewardConfig().w_foot_vel == 0.0 and reward_config("ballet").w_foot_vel == 0.0


def test_foot_height_term_by_hand_asks_for_a_foot_on_the_floor_where_the_reference_sinks_and_is_off_by_default():
    on_floor = np.zeros((1, 2))
    assert R.foot_height_term(on_floor, on_floor, 600.0)[0] == pytest.approx(1.0)
    sunk = np.array([[-0.02, 0.0]])  # a forecast's foot 2 cm into the floor asks for one on it
    assert R.foot_height_term(on_floor, sunk, 600.0)[0] == pytest.approx(1.0)
    assert R.foot_height_term(sunk, sunk, 600.0)[0] == pytest.approx((np.exp(-600 * 0.0004) + 1) / 2)
    lifted = np.array([[0.05, 0.0]])  # the reference lifts one foot 5 cm; the simulated one stays down
    assert R.foot_height_term(on_floor, lifted, 600.0)[0] == pytest.approx((np.exp(-600 * 0.0025) + 1) / 2)
    assert RewardConfig().w_foot_height == 0.0 and reward_config("dual").w_foot_height == 0.0
    with pytest.raises(ConfigError, match="w_foot_height"):
        reward_config("dual", w_foot_height=-0.1)


def test_foot_boxes_measure_a_foot_from_its_body_pose_as_the_geoms_lowest_point(problem):
    from core.envs.foot_height import FootBoxes, quat_z_row
    from core.reference import lowest_geom_z

    hum, ref = problem
    m, d = hum.model, mujoco.MjData(hum.model)
    feet = hum.body_ids[[k for k, p in enumerate(hum.plan) if p.role == "foot"]]
    boxes = FootBoxes(m, feet)
    rng = np.random.default_rng(4)
    for frame in (0, 57, 140):
        d.qpos[:] = ref.qpos[frame]
        d.qpos[3:7] = rng.normal(size=4)  # any root orientation, the feet upside down among them
        d.qpos[3:7] /= np.linalg.norm(d.qpos[3:7])
        mujoco.mj_kinematics(m, d)
        expected = [lowest_geom_z(m, d, np.flatnonzero(m.geom_bodyid == f)) for f in feet]
        from_mat = boxes.lowest_z(d.xpos[feet, 2], d.xmat[feet].reshape(-1, 3, 3)[:, 2])
        from_quat = boxes.lowest_z(d.xpos[feet, 2], quat_z_row(d.xquat[feet]))
        np.testing.assert_allclose(from_mat, expected, atol=1e-9)
        np.testing.assert_allclose(from_quat, expected, atol=1e-9)
    hand = hum.body_ids[[k for k, p in enumerate(hum.plan) if p.role == "hand"]][:1]
    with pytest.raises(ValueError, match="no box geom"):
        FootBoxes(m, hand)


def _posed(hum, qpos):
    """MjData of the humanoid after kinematics at each of qpos (T, nq)."""
    for q in qpos:
        d = mujoco.MjData(hum.model)
        d.qpos[:] = q
        mujoco.mj_kinematics(hum.model, d)
        yield d


def test_foot_height_term_charges_a_foot_that_stays_low_where_the_reference_lifts_it(problem):
    """The reference's feet are measured above its own floor (the lower foot's median height),
    the humanoid's above the simulated one."""
    from core.reference import lowest_geom_z

    hum, ref = problem
    rc = reward_config("ballet", w_foot_height=0.1)
    env = ImitationEnv(hum, ref, EnvConfig(num_envs=1, num_threads=1, init_noise=0.0), rc, seed=0)
    feet = env.feet
    ref_z = env.ref_arrays["feet_z"]  # (T, 2) the dancer's feet over its own floor
    assert ref_z.shape == (ref.frames, 2)
    world_z = np.array([[lowest_geom_z(hum.model, d, np.flatnonzero(hum.model.geom_bodyid == b))
                         for b in hum.body_ids[feet]] for d in _posed(hum, ref.qpos)])
    floor = np.median(world_z.min(axis=1))  # the lower foot's median: 11 mm into the floor (on the toes)
    assert floor == pytest.approx(-0.011, abs=0.005)
    np.testing.assert_allclose(ref_z, world_z - floor, atol=1e-9)
    frame = int(np.argmax(ref_z[:, 0]))  # the first foot at its highest
    assert ref_z[frame, 0] > 0.1
    env.reset(seed=0)
    env.reset_at(0, frame, noise=False)
    at_ref = env._gather()
    at_ref["xpos"][:, :, 2] -= floor  # the humanoid in the reference's pose, on the reference's floor
    no_action = np.zeros((1, env.residual.dim))
    _, imitation_ref, terms_ref = env._reward(at_ref, no_action, at_ref)
    assert terms_ref["foot_height"][0] == pytest.approx(1.0, abs=1e-6)
    low = {**at_ref, "xpos": at_ref["xpos"].copy()}
    low["xpos"][:, feet[0], 2] -= 0.05  # that foot 5 cm lower than the dancer's
    _, imitation_low, terms_low = env._reward(low, no_action, at_ref)
    assert terms_low["foot_height"][0] == pytest.approx((np.exp(-rc.k_foot_height * 0.0025) + 1) / 2, abs=1e-6)
    # the end-effector term sees the foot from the root too, so compare the foot-height term's share alone
    weights = sum(w for w in (rc.w_pose, rc.w_vel, rc.w_ee, rc.w_root, rc.w_root_vel, rc.w_com, rc.w_root_xy,
                                 rc.w_heading, rc.w_foot_vel, rc.w_foot_height))
    share = rc.w_foot_height * (terms_ref["foot_height"][0] - terms_low["foot_height"][0]) / weights
    others = rc.w_ee * (terms_ref["ee"][0] - terms_low["ee"][0]) / weights
    assert imitation_ref[0] - imitation_low[0] == pytest.approx(share + others)
    assert share > 0.02


def test_foot_velocity_term_charges_a_foot_that_slides_where_the_reference_does_not(problem):
    hum, ref = problem
    rc = reward_config("ballet", w_foot_vel=0.1, k_foot_vel=1.0)
    env = ImitationEnv(hum, ref, EnvConfig(num_envs=1, num_threads=1, init_noise=0.0), rc, seed=0)
    env.reset(seed=0)
    env.reset_at(0, 40, noise=False)
    after = env._gather()
    feet = env.feet
    assert [hum.plan[k].role for k in feet] == ["foot", "foot"]
    ref_vel = env._ref_now()["feet_vel_xy"]  # (1, 2, 2) the dancer's feet into frame 40
    np.testing.assert_allclose(ref_vel[0], (ref.body_pos[40, feet, :2] - ref.body_pos[39, feet, :2]) * ref.fps)
    as_ref = {"xpos": after["xpos"].copy()}
    as_ref["xpos"][:, feet, :2] -= ref_vel / env.config.policy_fps  # the feet moved as the reference's
    slid = {"xpos": as_ref["xpos"].copy()}
    slid["xpos"][:, feet[0], 0] -= 0.5 / env.config.policy_fps  # ... and one foot 0.5 m/s faster along x
    no_action = np.zeros((1, env.residual.dim))
    _, imitation_ref, terms_ref = env._reward(after, no_action, as_ref)
    _, imitation_slid, terms_slid = env._reward(after, no_action, slid)
    assert terms_ref["foot_vel"][0] == pytest.approx(1.0)
    assert terms_slid["foot_vel"][0] == pytest.approx((np.exp(-0.25) + 1.0) / 2)  # one foot of two slides
    # the other terms see the same state after the step, so the total falls by the term's share alone
    weights = sum(w for w in (rc.w_pose, rc.w_vel, rc.w_ee, rc.w_root, rc.w_root_vel, rc.w_com, rc.w_root_xy,
                                 rc.w_heading, rc.w_foot_vel))
    assert imitation_ref[0] - imitation_slid[0] == pytest.approx(rc.w_foot_vel * (1 - np.exp(-0.25)) / 2 / weights)
