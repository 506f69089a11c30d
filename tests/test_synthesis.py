"""Dual-policy control at tiny scale: a kinematic CVAE, a control policy tracking its
forecasts, and synthesis of new motion that varies with the seed."""
import dataclasses
import json

import numpy as np
import pytest
import torch

from kinematic_fixtures import TINY_DUAL_PPO, TINY_EVAL_SECONDS, core, train_tiny_dual


@pytest.fixture(scope="module")
def dual_job(tmp_path_factory):
    return train_tiny_dual(tmp_path_factory.mktemp("dual"))


def test_dual_env_tracks_forecasts_in_segments(dual_job):
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env

    job = load_dual_job(dual_job)
    problem = build_dual(job)
    # A band of root heights 1 m wide either side, and one body weight upwards: the humanoid
    # neither falls nor leaves the band in one segment (it rises ~0.3 m in 2 s).
    env = make_dual_env(job, problem, num_envs=2, segments=2, num_threads=1, init_noise=0.0, residual_mode="implicit",
                        fall_margin_m=1.0)
    obs = env.reset(seed=3)
    hold = np.zeros((2, env.act_dim))
    hold[:, env.nh + 2] = 1.0
    zd = problem.forecaster.z_dim
    assert zd == 8  # the tiny CVAE's latent size
    assert obs.shape == (2, env.obs_dim) and env.obs_dim == 1 + 4 + 2 * env.nh + 6 + 1 + env.nh + 4 + zd
    first_z = obs[:, -zd:].copy()
    assert np.array_equal(first_z, env.z) and np.abs(first_z).max() > 0, "the state holds the forecast's z"
    assert not np.allclose(first_z[0], first_z[1]), "each env's forecast has its own z"
    # The first target is the forecast's next frame: u = q_hat + du with du = 0.
    first_target = env._ref_targets().copy()
    assert np.allclose(first_target, env.seg["qpos"][:, 1, 7:])
    ever_done = np.zeros(2, dtype=bool)
    for _ in range(env.future):
        obs, rew, done, info = env.step(hold)
        ever_done |= done
        assert np.isfinite(obs).all() and np.isfinite(rew).all()
    # Envs that never fell moved on to a new segment that starts where the humanoid is.
    alive = ~ever_done
    assert alive.any()
    for i in np.flatnonzero(alive):
        assert env.k[i] == 0 and env.seg_count[i] == 1
        assert np.allclose(env.seg["qpos"][i, 0], env.datas[i].qpos)
        assert np.array_equal(obs[i, -zd:], env.z[i]) and not np.allclose(env.z[i], first_z[i]), "a new z per segment"


def test_leaving_the_data_heights_upwards_ends_an_episode(dual_job):
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env

    job = load_dual_job(dual_job)
    problem = build_dual(job)
    env = make_dual_env(job, problem, num_envs=2, segments=0, num_threads=1, init_noise=0.0, residual_mode="implicit")
    top = max(float(problem.clips.qpos[i][:, 2].max()) for i in problem.train) + problem.lift_m
    assert env.flight_z == pytest.approx(top + job.env.fall_margin_m)
    env.reset(seed=0)
    env.auto_reset = False
    lift = np.zeros((2, env.act_dim))
    lift[0, env.nh + 2] = 3.0  # env 0: three body weights upwards; env 1: no residual force
    for step in range(30):
        z_before = env.datas[0].qpos[2]
        _, _, done, info = env.step(lift)
        if done[0]:
            break
    assert done[0] and info["flew"][0] and info["fell"][0] and not info["unstable"][0]
    assert env.datas[0].qpos[2] > env.flight_z >= z_before, "ends on the step that crosses the band's top"
    assert not info["flew"][1]


def test_a_restart_gets_up_where_the_humanoid_is(dual_job):
    from core.kinematic.poses import root_start
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env

    job = load_dual_job(dual_job)
    env = make_dual_env(job, build_dual(job), num_envs=1, segments=0, num_threads=1, init_noise=0.0)
    env.auto_reset = False
    env.reset(seed=4)
    for _ in range(10):
        env.step(np.zeros((1, env.act_dim)))
    env.datas[0].qpos[0:2] += [3.0, -4.0]  # somewhere the data never was
    xy, h = root_start(env.datas[0].qpos)
    env.restart_in_place(0)
    env._observe(env._gather())
    new_xy, new_h = root_start(env.datas[0].qpos)
    np.testing.assert_allclose(new_xy, xy, atol=1e-9)
    assert abs((new_h - h + np.pi) % (2 * np.pi) - np.pi) < 1e-9
    # the history and the forecast were moved along: the forecast starts where the body is
    np.testing.assert_allclose(env.history[0, -1, :2], xy, atol=1e-9)
    assert np.linalg.norm(env.seg["qpos"][0, 1, :2] - xy) < 0.2


def test_an_adaptive_start_replays_the_simulated_past_of_a_failed_segment(dual_job):
    from core.synthesis.dual_env import FAILED_PASTS
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env

    job = load_dual_job(dual_job)
    problem = build_dual(job)
    env = make_dual_env(job, problem, num_envs=2, segments=3, num_threads=1, init_noise=0.0, residual_mode="implicit",
                        adaptive_start=1.0)
    env.reset(seed=5)
    first_past = env.history.copy()
    lift = np.zeros((2, env.act_dim))
    lift[0, env.nh + 2] = 3.0  # env 0 flies off (a failure) within its first segment
    for _ in range(40):
        _, _, done, info = env.step(lift)
        if done[0]:
            break
    assert done[0] and info["fell"][0] and env.failed_count == 1
    np.testing.assert_allclose(env.failed_pasts[0], first_past[0], atol=1e-5)
    # the next episode started from that past (same place, same pose), not from the data
    np.testing.assert_allclose(env.datas[0].qpos[:2], first_past[0, -1, :2], atol=1e-5)
    np.testing.assert_allclose(env.datas[0].qpos[3:], first_past[0, -1, 3:], atol=1e-5)

    # Env 1 runs on into its second segment; a failure within adaptive_start_lead_s of that
    # segment's start is charged to the segment before (whose start may not be falling yet).
    second = make_dual_env(job, problem, num_envs=1, segments=3, num_threads=1, init_noise=0.0, adaptive_start=1.0,
                           fall_margin_m=1.0)
    second.reset(seed=6)
    start = second.history[0].copy()
    hold = np.zeros((1, second.act_dim))
    hold[:, second.nh + 2] = 1.0
    for _ in range(second.future):
        _, _, done, _ = second.step(hold)
        assert not done[0]
    assert second.seg_count[0] == 1 and second.k[0] == 0
    np.testing.assert_allclose(second.seg_past[0, 0], second.history[0])
    second._count_failures(np.array([True]))
    np.testing.assert_allclose(second.failed_pasts[0], start, atol=1e-5)
    second.k[0] = round(second.config.adaptive_start_lead_s * second.config.policy_fps)
    second._count_failures(np.array([True]))
    np.testing.assert_allclose(second.failed_pasts[1], second.history[0], atol=1e-5)

    # the pasts go with the env's state into a checkpoint, and come back
    restored = make_dual_env(job, problem, num_envs=1, segments=3, num_threads=1, adaptive_start=1.0)
    restored.load_state_dict(second.state_dict())
    assert restored.failed_count == 2 and len(second.state_dict()["failed_pasts"]) == 2 <= FAILED_PASTS
    np.testing.assert_array_equal(restored.failed_pasts[:2], second.failed_pasts[:2])
    # without adaptive starts nothing is kept
    plain = make_dual_env(job, problem, num_envs=2, segments=3, num_threads=1, init_noise=0.0, residual_mode="implicit")
    plain.reset(seed=5)
    for _ in range(40):
        _, _, done, _ = plain.step(lift)
        if done[0]:
            break
    assert done[0] and plain.failed_count == 0


def test_a_fast_simulated_past_is_forecast_from_the_reference_it_tracked(dual_job):
    """env.reference_past_above_m_s: past that speed, a segment after the episode's first is
    forecast from the reference just tracked (moved to the humanoid), not the simulated past."""
    from core.kinematic.poses import root_start
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env

    job = load_dual_job(dual_job)
    problem = build_dual(job)

    def second_segment(above, first_len):
        env = make_dual_env(job, problem, num_envs=1, segments=3, num_threads=1, init_noise=0.0, fall_margin_m=1.0,
                            reference_past_above_m_s=above)
        env.reset(seed=6)
        env.seg_len[0] = first_len  # a short first segment: the past also holds frames from before it
        tracked = env.seg["qpos"][0, :first_len + 1].copy()
        tracked[:, 2] -= env.lift
        hold = np.zeros((1, env.act_dim))
        hold[:, env.nh + 2] = 1.0
        for _ in range(first_len):
            _, _, done, _ = env.step(hold)
            assert not done[0]
        assert env.seg_count[0] == 1 and env.k[0] == 0
        return env, tracked

    p = problem.forecaster.past
    for first_len in (problem.forecaster.future, 10):
        env, tracked = second_segment(0.0, first_len)
        used, sim = env.seg_past[0, 0], env.history[0]
        keep = max(0, p - tracked.shape[0])  # simulated frames before the first segment's start
        np.testing.assert_allclose(used[keep:, 7:], tracked[-(p - keep):, 7:])  # the reference's joint angles
        np.testing.assert_allclose(used[:keep, 7:], sim[:keep, 7:])
        np.testing.assert_allclose(used[keep:, 2], tracked[-(p - keep):, 2])  # its heights (unlifted)
        np.testing.assert_allclose(root_start(used[-1])[0], root_start(sim[-1])[0], atol=1e-9)  # placed at the humanoid
        np.testing.assert_allclose(root_start(used[-1])[1], root_start(sim[-1])[1], atol=1e-9)
        assert not np.allclose(used[:, 7:], sim[:, 7:])
    # slower than the setting, or without it: the simulated past, as the paper's Alg. 1
    for above in (100.0, None):
        env, _ = second_segment(above, problem.forecaster.future)
        np.testing.assert_array_equal(env.seg_past[0, 0], env.history[0])


def test_a_runner_about_to_fall_slows_to_the_walk_that_matches_its_pose(dual_job):
    """The run guard (core.synthesis.run_guard): a character faster than GUARD_SPEED_M_S whose
    root is within steering.run_guard_m of the fall line starts a new segment at once, forecast
    from the training walk whose last pose matches its own, placed where it stands; once per
    segment, only when steering (synthesis) asks for it, and never for a walker."""
    from core.kinematic.poses import root_start
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env
    from core.synthesis.run_guard import GUARD_SPEED_M_S, GUARD_WINDOW_FRAMES, WalkMatcher
    from core.synthesis.steering import SpeedSteering

    job = load_dual_job(dual_job)
    problem = build_dual(job)
    clips, fps, p = problem.clips, problem.clips.fps, problem.forecaster.past

    # the matcher: a stretch of a walk is its own best match, and comes back placed as it was
    matcher = WalkMatcher.of(clips, problem.train, p)
    walk = clips.qpos[problem.train[0]]
    np.testing.assert_allclose(matcher.past_for(walk[20:20 + p]), walk[20:20 + p], atol=1e-9)
    # a clip faster than GUARD_SPEED_M_S is a run, and not a walk to slow to
    runs = dataclasses.replace(clips, qpos=[q.copy() for q in clips.qpos])
    for q in runs.qpos:
        q[:, 0] = np.arange(q.shape[0]) * 3.0 / fps
    assert WalkMatcher.of(runs, problem.train, p) is None

    def guarded_step(steering, speed_m_s, margin_above_fall_line):
        """One step of a humanoid whose past ran at speed_m_s along x, the fall line set
        margin_above_fall_line below its root: (env, the history a guard would match from)."""
        env = make_dual_env(job, problem, num_envs=1, segments=0, num_threads=1, init_noise=0.0)
        env.steering = steering
        env.reset(seed=6)
        hold = np.zeros((1, env.act_dim))
        hold[:, env.nh + 2] = 1.0
        env.step(hold)  # into the segment (k = 1): a guard does not cut a segment at its first frame
        env.fall_z = env.datas[0].qpos[2] - margin_above_fall_line
        x_now = env.datas[0].qpos[0]
        env.history[0, 1:, 0] = x_now - (p - np.arange(1, p)) * speed_m_s / fps  # the next step shifts it in
        env.history[0, 1:, 1] = env.datas[0].qpos[1]
        env.step(hold)
        return env

    steer = SpeedSteering(1.0, candidates=2, max_tempo=1.0, run_guard_m=0.2)
    env = guarded_step(steer, 3.0, 0.1)
    assert env.guards == 1 and env.guarded[0] and env.seg_count[0] == 1 and env.k[0] == 0
    used, sim = env.seg_past[0, 0], env.history[0]
    np.testing.assert_allclose(used, matcher.past_for(sim), atol=1e-12)  # the walk matched to the humanoid's pose
    np.testing.assert_allclose(root_start(used[-1])[0], root_start(sim[-1])[0], atol=1e-9)  # where it stands
    np.testing.assert_allclose(root_start(used[-1])[1], root_start(sim[-1])[1], atol=1e-9)
    assert np.linalg.norm(np.diff(used[:, :2], axis=0), axis=1).mean() * fps < GUARD_SPEED_M_S  # a walk
    # the walk it starts is not cut again, though the humanoid is still fast and low
    env.history[0, -GUARD_WINDOW_FRAMES:, 0] = env.history[0, -1, 0] - np.arange(GUARD_WINDOW_FRAMES)[::-1] * 3.0 / fps
    env.step(np.zeros((1, env.act_dim)))
    assert env.guards == 1 and env.seg_count[0] == 1
    # no guard: a walker, a root well above the fall line, the guard off, or training (no steering)
    for steering, speed, margin in ((steer, 1.0, 0.1), (steer, 3.0, 0.3),
                                    (dataclasses.replace(steer, run_guard_m=0.0), 3.0, 0.1), (None, 3.0, 0.1)):
        env = guarded_step(steering, speed, margin)
        assert env.guards == 0 and env.seg_count[0] == 0 and env.k[0] == 2, (steering, speed, margin)
    with pytest.raises(ValueError, match="run_guard_m"):
        SpeedSteering(1.0, run_guard_m=float("nan"))


def test_synthesize_any_length_and_seed_varies(dual_job, tmp_path):
    outs = []
    for seed in (1, 2):
        out = tmp_path / f"syn{seed}.npz"
        proc = core("synthesize", dual_job, "--seconds", 4, "--seed", seed, "--out", out, "--json")
        assert proc.returncode == 0, proc.stderr
        fig = json.loads(proc.stdout.strip().splitlines()[-1])
        assert fig["frames"] == 121 and fig["realtime_factor"] > 1
        assert fig["falls"] >= fig["flights"] + fig["blowups"] and fig["residual_force_mean_n"] >= 0
        assert isinstance(fig["run_guards"], int) and fig["run_guards"] >= 0
        assert fig["speed_m_s"] >= 0 and fig["foot_skating_m_s"] >= 0 and abs(fig["net_turn_rad_s"]) < 30
        assert fig["foot_slip_m_s"] >= 0, "the humanoid's feet are boxes: their corners' slip is a figure"
        with np.load(out) as z:
            for key in ("qpos", "body_pos", "body_quat", "residual_force", "residual_point", "foot_contact", "body_names", "fps"):
                assert key in z.files, key
            assert z["qpos"].shape[0] == 121 and np.isfinite(z["qpos"]).all()
            assert z["restart_frames"].shape == (fig["falls"],) and (np.diff(z["restart_frames"]) > 0).all()
            outs.append(z["qpos"].copy())
    assert not np.allclose(outs[0], outs[1])


def test_train_dual_warm_starts_with_longer_episodes(dual_job, tmp_path):
    from core.jobs import load_checkpoint

    config = tmp_path / "longer.json"
    config.write_text(json.dumps({"kinematic": "unused: --kinematic gives it", "ppo": TINY_DUAL_PPO}))
    proc = core("train-dual", config, "--job-dir", tmp_path / "longer", "--init-from", dual_job,
                "--kinematic", json.loads((dual_job / "config.json").read_text())["kinematic"],
                "--segments", 8, "--iterations", 1, "--envs", 4, "--threads", 1, "--quiet")
    assert proc.returncode == 0, proc.stderr
    meta = load_checkpoint(tmp_path / "longer")[0]
    assert meta["iteration"] == 1 and meta["init_from"]["job_dir"] == str(dual_job)
    assert json.loads((tmp_path / "longer" / "config.json").read_text())["segments"] == 8


def test_new_dual_jobs_drop_the_yaw_torque_and_saved_ones_keep_what_they_had(dual_job, tmp_path):
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env, resolve_dual

    saved = json.loads((dual_job / "config.json").read_text())
    assert saved["env"]["implicit_yaw_torque"] is False, "the tiny job was trained without it, and says so"
    job = load_dual_job(dual_job)
    env = make_dual_env(job, build_dual(job), num_envs=1, segments=1, num_threads=1)
    assert list(env.residual.torque_mask) == [1.0, 1.0, 0.0], "roll and pitch stay, the vertical goes"
    assert resolve_dual({"kinematic": saved["kinematic"], "env": {"implicit_yaw_torque": True}}).env.implicit_yaw_torque
    # A job folder written before the option existed was trained with the paper's 6-D root wrench.
    del saved["env"]["implicit_yaw_torque"]
    old = tmp_path / "old"
    old.mkdir()
    (old / "config.json").write_text(json.dumps(saved))
    assert load_dual_job(old).env.implicit_yaw_torque
    assert not resolve_dual(saved).env.implicit_yaw_torque


def test_new_dual_jobs_observe_a_canonical_tilt_and_saved_ones_keep_what_they_had(dual_job, tmp_path):
    from core.synthesis.job import load_dual_job, resolve_dual

    saved = json.loads((dual_job / "config.json").read_text())
    assert saved["env"]["canonical_tilt"] is True and load_dual_job(dual_job).env.canonical_tilt
    del saved["env"]["canonical_tilt"]
    old = tmp_path / "old"
    old.mkdir()
    (old / "config.json").write_text(json.dumps(saved))
    assert not load_dual_job(old).env.canonical_tilt, "a job written before the setting was trained without it"
    assert resolve_dual(saved).env.canonical_tilt


def test_synthesize_refuses_a_directory_without_policy(tmp_path):
    proc = core("synthesize", tmp_path, "--seconds", 1, "--out", tmp_path / "x.npz")
    assert proc.returncode != 0 and "policy.pt" in proc.stderr and not (tmp_path / "x.npz").exists()


def test_synthesis_skips_the_reward_and_plays_the_same_motion(dual_job, monkeypatch):
    """Nothing learns from a synthesis's reward: its env computes none (the terms were 17 % of
    a step), and the motion is the one a rewarded env plays, to the bit."""
    from core.envs.imitation import ImitationEnv
    from core.synthesis.synthesize import load_synthesizer, synthesize

    synth = load_synthesizer(dual_job)
    calls = []
    real_reward = ImitationEnv._reward
    monkeypatch.setattr(ImitationEnv, "_reward", lambda self, *a: calls.append(1) or real_reward(self, *a))
    skipped = synthesize(synth, 2, seed=4)
    assert not calls
    monkeypatch.setattr(ImitationEnv, "rewarded", property(lambda self: True, lambda self, value: None), raising=False)
    rewarded = synthesize(synth, 2, seed=4)
    assert len(calls) == 60
    np.testing.assert_array_equal(skipped["qpos"], rewarded["qpos"])
    np.testing.assert_array_equal(skipped["residual_force"], rewarded["residual_force"])


def test_synthesis_samples_the_policy_reproducibly_or_plays_its_mean(dual_job):
    from core.synthesis.synthesize import load_synthesizer, synthesize

    synth = load_synthesizer(dual_job)
    a, b = synthesize(synth, 2, seed=1), synthesize(synth, 2, seed=1)
    np.testing.assert_array_equal(a["qpos"], b["qpos"])  # the action noise is seeded
    mean = synthesize(synth, 2, seed=1, mean_action=True)
    assert not np.allclose(a["qpos"], mean["qpos"])
    np.testing.assert_array_equal(mean["qpos"], synthesize(synth, 2, seed=1, mean_action=True)["qpos"])


def test_a_dual_job_keeps_its_best_policy_by_falls_and_synthesis_plays_it(dual_job, tmp_path):
    """Evaluated after its first and last iteration (evals.jsonl: falls, gait figures); best.pt
    is the one with the fewest falls (then the least residual force and skating), and synthesis loads it."""
    from core.jobs import load_policy, policy_file
    from core.jobs.evals import read_evals
    from core.synthesis.gait_eval import gait_quality_key
    from core.synthesis.synthesize import load_synthesizer

    records = read_evals(dual_job)
    assert [r["iteration"] for r in records] == [1, 2]
    for r in records:
        assert r["seconds"] == pytest.approx(TINY_EVAL_SECONDS, abs=0.05) and r["falls"] >= 0
        assert {"speed_m_s", "stance_left_pct", "residual_force_mean_n", "residual_force_body_weight_ratio",
                "foot_skating_m_s"} <= set(r)
    best = max(records, key=gait_quality_key)
    assert [r for r in records if r["best"]][-1] == best
    assert json.loads((dual_job / "best.json").read_text())["iteration"] == best["iteration"]
    assert policy_file(dual_job)[1] == "best"
    shipped = load_policy(dual_job / "best.pt").policy.state_dict()
    played = load_synthesizer(dual_job).policy.policy.state_dict()
    assert all(torch.equal(shipped[k], played[k]) for k in shipped)
    # fewer falls beat less force; equal falls: less force and less skating win, 0.01 m/s of
    # skating against 1 % of body weight
    def rec(falls, force, skating):
        return {"falls": falls, "residual_force_body_weight_ratio": force, "foot_skating_m_s": skating}
    assert gait_quality_key(rec(1, 0.9, 1.0)) > gait_quality_key(rec(2, 0.1, 0.3))
    assert gait_quality_key(rec(2, 0.10, 0.4)) > gait_quality_key(rec(2, 0.11, 0.4))
    assert gait_quality_key(rec(0, 0.180, 0.419)) < gait_quality_key(rec(0, 0.165, 0.429))
    # the bundled model's iterations 1112 and 622 as their job evaluated them: session 23's choice
    assert gait_quality_key(rec(0, 0.1799, 0.422)) > gait_quality_key(rec(0, 0.1764, 0.4275))
    assert gait_quality_key(rec(0, 0.5, 0.9)) > gait_quality_key({"falls": 0, "residual_force_mean_n": 10})


def test_a_steered_segment_is_the_nearest_of_its_draws_and_carries_its_z(dual_job):
    from core.kinematic.poses import PoseLayout, features
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env
    from core.synthesis.steering import SpeedSteering, clip_speeds, forecast_speeds
    from core.synthesis.synthesize import steering_for

    job = load_dual_job(dual_job)
    problem = build_dual(job)
    data = float(np.median(clip_speeds(problem.clips, problem.train)))
    assert 0.3 < data < 3.0 and steering_for(problem) == SpeedSteering(data)  # the default: toward the data
    assert steering_for(problem, 4, 2.0) == SpeedSteering(2.0, 4)
    assert steering_for(problem, candidates=1, max_tempo=1) is None  # the paper's single draw
    assert steering_for(problem, candidates=1) == SpeedSteering(data, 1)  # one draw, sped up when slow
    assert steering_for(problem, straighten=2.0) == SpeedSteering(data, straighten=2.0)
    layout = PoseLayout.for_nq(problem.humanoid.model.nq)
    for target in (0.0, 5.0):  # slower and faster than anything: the slowest, then the fastest draw
        env = make_dual_env(job, problem, num_envs=3, segments=0, seed=4, num_threads=1, init_noise=0.0)
        env.steering = SpeedSteering(target, 6, max_tempo=1.0)
        env.reset(seed=4)
        past = np.stack([features(env.history[i], problem.clips.fps) for i in range(3)]).astype(np.float32)
        draws, zs = problem.forecaster(past, 6, seed=env.forecast_seed, return_z=True)
        speeds = forecast_speeds(draws, layout)  # (6, 3)
        assert (speeds.max(axis=0) - speeds.min(axis=0) > 1e-3).all(), "the draws differ in speed"
        chosen = speeds.argmin(axis=0) if target == 0 else speeds.argmax(axis=0)
        np.testing.assert_allclose(env.z, zs[chosen, np.arange(3)], atol=1e-6)
        played = np.linalg.norm(np.diff(env.seg["qpos"][:, 1:, :2], axis=1), axis=2).mean(axis=1) * env.config.policy_fps
        np.testing.assert_allclose(played, forecast_speeds(draws[chosen, np.arange(3)][:, 1:], layout), rtol=0.05)


def test_a_slow_forecast_is_played_faster_in_a_shorter_segment_then_the_next_one_comes(dual_job):
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env
    from core.synthesis.steering import SpeedSteering

    job = load_dual_job(dual_job)
    problem = build_dual(job)
    played = {}
    for tempo in (1.0, 1.5):  # toward 5 m/s, faster than any draw: the fastest, then sped up 1.5 x
        env = make_dual_env(job, problem, num_envs=2, segments=0, seed=4, num_threads=1, init_noise=0.0)
        env.steering = SpeedSteering(5.0, 3, max_tempo=tempo)
        env.reset(seed=4)
        f = env.future
        length = f if tempo == 1.0 else int(f / 1.5)
        assert env.seg_len.tolist() == [length, length]
        seg = env.seg["qpos"][:, :length + 1]
        played[tempo] = np.linalg.norm(np.diff(seg[:, 1:, :2], axis=1), axis=2).mean(axis=1) * env.config.policy_fps
        np.testing.assert_array_equal(env.seg["qpos"][:, length + 1:], np.repeat(seg[:, -1:], f - length, axis=1))
        first = env.seg["qpos"].copy()
        for step in range(1, length + 2):  # the steps' bookkeeping (the tiny policy may fall)
            env._advance()
            np.testing.assert_allclose(env._phase()[:, 0], min(step, length) / length)
        env._end_of_step(np.zeros(2, dtype=bool))  # the segment is played: the next forecast
        assert env.k.tolist() == [0, 0] and not np.allclose(env.seg["qpos"], first)
    np.testing.assert_allclose(played[1.5], played[1.0] * 1.5, rtol=0.08)


def test_a_straightened_segment_turns_less_by_the_gain_times_the_humanoids_drift(dual_job):
    """steering.straighten: the next segment is the drawn forecast with its yaw rate lowered by
    gain x the humanoid's mean turning (DriftAverage over its segments), the poses unchanged;
    a humanoid that did not turn gets the draw as it is."""
    from core.kinematic.poses import HINGES_START, ROOT_QUAT, PoseLayout, features, heading, root_start, to_qpos, yaw_quat
    from core.rotations import quat_mul
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env
    from core.synthesis.steering import SpeedSteering

    job = load_dual_job(dual_job)
    problem = build_dual(job)
    fps = problem.clips.fps
    env = make_dual_env(job, problem, num_envs=2, segments=0, seed=4, num_threads=1, init_noise=0.0)
    env.steering = SpeedSteering(0.0, 1, max_tempo=1.0, straighten=3.0)
    env.reset(seed=4)
    env.steps_taken += int(2 * fps)  # 2 s since the segments started
    env.history[0, -1, ROOT_QUAT] = quat_mul(yaw_quat(0.2), env.history[0, -1, ROOT_QUAT])  # env 0 turned 0.2 rad left
    env.seg_count[:] = 1
    env._forecast([0, 1])
    drift = (1 - np.exp(-2.0 / 20.0)) * 0.1  # one 2 s segment at 0.1 rad/s into a 20 s average
    np.testing.assert_allclose(env.drift.value, [drift, 0.0], atol=1e-9)
    past = np.stack([features(env.seg_past[0, i], fps) for i in range(2)]).astype(np.float32)
    drawn = problem.forecaster(past, 1, seed=env.forecast_seed)[0]  # (2, f, D): the draws _forecast took
    layout = PoseLayout.for_nq(problem.humanoid.model.nq)
    for i, correction in ((0, 3.0 * drift), (1, 0.0)):
        played = drawn[i].astype(float)
        played[:, layout.yaw_rate] -= correction
        want = to_qpos(played, fps, *root_start(env.history[i, -1]))
        got = env.seg["qpos"][i, 1:]
        np.testing.assert_allclose(heading(got[:, ROOT_QUAT]), heading(want[:, ROOT_QUAT]), atol=1e-5)
        np.testing.assert_allclose(got[:, HINGES_START:], want[:, HINGES_START:], atol=1e-6)  # the poses are the draw's
    assert 3.0 * drift * env.seg_len[0] / fps > 100 * 1e-5  # the correction shows well above the tolerance


def test_synthesize_cli_steers_or_plays_one_draw_and_refuses_bad_values(dual_job, tmp_path):
    runs = {}
    for name, flags in {"steered": [], "one_draw": ["--candidates", "1"], "slow": ["--speed", "0"],
                        "unguarded": ["--run-guard", "0"], "straightened": ["--straighten", "3"]}.items():
        out = tmp_path / f"{name}.npz"
        proc = core("synthesize", dual_job, "--seconds", 2, "--seed", 3, "--out", out, *flags)
        assert proc.returncode == 0, proc.stderr
        with np.load(out) as z:
            runs[name] = z["qpos"].copy()
    assert not np.allclose(runs["steered"], runs["one_draw"]) and not np.allclose(runs["steered"], runs["slow"])
    for flags, message in ((["--candidates", "0"], "--candidates must be at least 1"),
                           (["--speed", "-2"], "--speed must be a speed >= 0"),
                           (["--max-tempo", "0.5"], "--max-tempo must be from 1 to 3"),
                           (["--run-guard", "-0.1"], "--run-guard must be a margin from 0 (off) to 1 m"),
                           (["--run-guard", "nan"], "--run-guard must be a margin"),
                           (["--straighten", "-1"], "--straighten must be a gain from 0 (off) to 10")):
        out = tmp_path / "bad.npz"
        proc = core("synthesize", dual_job, "--seconds", 1, "--out", out, *flags)
        assert proc.returncode != 0 and message in proc.stderr and not out.exists(), proc.stderr


def test_a_dual_job_evaluates_several_seeds_and_moves_its_residual_weight_with_them(dual_job, tmp_path):
    """evaluation.seeds: every evaluation plays each seed and pools them (falls summed, figures
    averaged, each seed's own kept); reward.w_residual_max: the weight each evaluation trained
    at follows the curriculum's rule (up after one with no fall leaning on more than the
    target, down otherwise), starting from the preset's."""
    from core.jobs.evals import read_evals

    cfg = json.loads((dual_job / "config.json").read_text())
    cfg["kinematic"] = str(dual_job / cfg["kinematic"])  # an absolute path stays as it is
    cfg.update(reward={"w_residual_max": 0.4, "residual_target": 0.0, "residual_step": 0.1},
               evaluation={"interval_s": 1e-9, "seconds": 1.0, "seeds": [0, 3]})
    cfg.pop("budget")
    (tmp_path / "c.json").write_text(json.dumps(cfg))
    proc = core("train-dual", tmp_path / "c.json", "--job-dir", tmp_path / "job", "--iterations", 3, "--envs", 4,
                "--threads", 1, "--quiet")
    assert proc.returncode == 0, proc.stderr
    records = read_evals(tmp_path / "job")
    assert len(records) == 3
    weight = 0.15  # the dual preset's w_residual
    for r in records:
        assert r["seeds"] == [0, 3] and [s["seed"] for s in r["per_seed"]] == [0, 3]
        assert r["falls"] == sum(s["falls"] for s in r["per_seed"]) and r["success"] == (r["falls"] == 0)
        assert r["seconds"] == pytest.approx(2.0, abs=0.1)  # two plays of 1 s
        assert r["residual_force_mean_n"] == pytest.approx(np.mean([s["residual_force_mean_n"] for s in r["per_seed"]]),
                                                          abs=0.06)
        assert 0 < r["residual_force_body_weight_ratio"] < 5
        assert r["residual_weight"] == pytest.approx(weight)
        weight = min(0.4, weight + 0.1) if r["success"] else max(0.15, weight - 0.1)


def test_pooled_figures_add_counts_and_average_rates():
    from core.synthesis.gait_eval import pooled_figures

    a = {"seconds": 10.0, "frames": 301, "falls": 1, "flights": 0, "blowups": 0, "residual_force_mean_n": 100.0,
         "speed_m_s": 1.0, "running_pct": 0.0, "wall_s": 1.0, "realtime_factor": 10.0, "distance_m": 10.0}
    b = {**a, "falls": 0, "residual_force_mean_n": 300.0, "speed_m_s": 3.0, "running_pct": 100.0, "wall_s": 3.0}
    pooled = pooled_figures([a, b], [0, 1])
    assert pooled["falls"] == 1 and pooled["seconds"] == 20.0 and pooled["frames"] == 602 and not pooled["success"]
    assert pooled["residual_force_mean_n"] == 200.0 and pooled["speed_m_s"] == 2.0 and pooled["running_pct"] == 50.0
    assert pooled["realtime_factor"] == 5.0  # 20 s played in 4 s
    assert pooled["per_seed"][1] == {"seed": 1, "falls": 0, "residual_force_mean_n": 300.0, "running_pct": 100.0}
    assert pooled_figures([b], [7])["success"]


def test_dual_evaluation_settings_are_checked():
    from core.config_util import ConfigError
    from core.synthesis.gait_eval import GaitEvaluationConfig
    from core.synthesis.job import resolve_dual

    assert GaitEvaluationConfig(seed=4).played_seeds() == [4]
    assert GaitEvaluationConfig(seeds=[0, 1]).played_seeds() == [0, 1]
    for bad in ([], [0.5], "0", [True]):
        with pytest.raises(ConfigError, match="evaluation.seeds"):
            GaitEvaluationConfig(seeds=bad)
    with pytest.raises(ConfigError, match="needs evaluation.interval_s > 0"):
        resolve_dual({"kinematic": "k", "reward": {"w_residual_max": 0.4}, "evaluation": {"interval_s": 0}})


def test_a_dual_job_scales_its_kinematic_models_humanoids_torque_limits(dual_job):
    from core.config_util import ConfigError
    from core.synthesis.job import build_dual, load_dual_job, resolve_dual

    job = load_dual_job(dual_job)
    assert job.torque_scale == 1.0  # a job saved before the setting: the limits it had
    base = build_dual(job).humanoid
    stronger = build_dual(dataclasses.replace(job, torque_scale=1.5)).humanoid
    np.testing.assert_allclose(stronger.model.actuator_forcerange, 1.5 * base.model.actuator_forcerange)
    assert stronger.spec.actuators[0].forcerange[1] == pytest.approx(1.5 * base.spec.actuators[0].forcerange[1])
    for bad in (0, -1, "2", True, 11):
        with pytest.raises(ConfigError, match="torque_scale"):
            resolve_dual({"kinematic": "k", "torque_scale": bad})


def test_a_dual_job_with_the_foot_terms_reads_its_forecasts_feet(dual_job):
    import mujoco

    from core.envs.imitation import horizontal_velocities
    from core.reference import lowest_geom_z
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env

    job = load_dual_job(dual_job)
    job = dataclasses.replace(job, reward=dataclasses.replace(job.reward, w_foot_vel=0.1, w_foot_height=0.1))
    env = make_dual_env(job, build_dual(job), num_envs=2, segments=2, num_threads=1, init_noise=0.0)
    env.reset(seed=3)
    feet = env.velocity_feet
    assert feet is not None and len(feet) == 2
    # each segment's feet velocities are those of its own frames (the first: from the humanoid's pose)
    n = env.seg_len[0] + 1  # a quickened segment is padded after its last frame
    np.testing.assert_allclose(env.seg["feet_vel_xy"][0, :n],
                               horizontal_velocities(env.seg["body_pos"][0, :n][:, feet], env.config.policy_fps))
    # and its feet heights those of its own poses (by the kinematics of its qpos) above its
    # own floor, the median height of the lower foot over its frames
    model, data = env.model, mujoco.MjData(env.model)
    world_z = []
    for q in env.seg["qpos"][0, :n]:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        world_z.append([lowest_geom_z(model, data, np.flatnonzero(model.geom_bodyid == b)) for b in env.body_ids[feet]])
    world_z = np.array(world_z)
    np.testing.assert_allclose(env.seg["feet_z"][0, :n], world_z - np.median(world_z.min(axis=1)), atol=1e-9)
    _, _, _, info = env.step(np.zeros((2, env.act_dim)))
    for term in ("foot_vel", "foot_height"):
        assert np.all((info["terms"][term] > 0) & (info["terms"][term] <= 1))
