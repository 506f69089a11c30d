"""Speed steering of synthesis: of K forecasts drawn from one past, the one nearest the target
speed is played (core.synthesis.steering), with the z it was decoded from."""
import numpy as np
import pytest

from kinematic_fixtures import core, train_tiny_dual


@pytest.fixture(scope="module")
def dual_job(tmp_path_factory):
    return train_tiny_dual(tmp_path_factory.mktemp("dual"))


def test_pick_takes_the_forecast_nearest_the_target_speed():
    from core.kinematic.poses import PoseLayout
    from core.synthesis.steering import SpeedSteering, forecast_speeds

    layout = PoseLayout.for_nq(35)
    feats = np.zeros((3, 2, 5, layout.dim))  # 3 draws x 2 characters x 5 frames
    feats[..., layout.vel.start] = np.array([[0.5, 2.0], [1.0, 1.4], [1.6, 3.0]])[:, :, None]  # forward m/s
    feats[1, 1, :, layout.vel.start + 1] = 0.48  # draw 1 of character 1 also moves sideways: 1.48 m/s
    np.testing.assert_allclose(forecast_speeds(feats, layout), [[0.5, 2.0], [1.0, 1.48], [1.6, 3.0]])
    assert SpeedSteering(1.2).pick(feats, layout).tolist() == [1, 1]
    assert SpeedSteering(1.4).pick(feats, layout).tolist() == [2, 1]
    assert SpeedSteering(0.0).pick(feats, layout).tolist() == [0, 1]


@pytest.mark.parametrize("speed, candidates, message", [
    (float("nan"), 8, "finite"), (-1.0, 8, ">= 0"), (1.0, 0, "whole number >= 1"), (1.0, 2.5, "whole number")])
def test_steering_refuses_a_meaningless_setting(speed, candidates, message):
    from core.synthesis.steering import SpeedSteering

    with pytest.raises(ValueError, match=message):
        SpeedSteering(speed, candidates)


def test_a_steered_segment_is_the_nearest_of_its_draws_and_carries_its_z(dual_job):
    from core.kinematic.poses import PoseLayout, features
    from core.synthesis.job import build_dual, load_dual_job, make_dual_env
    from core.synthesis.steering import SpeedSteering, clip_speeds, forecast_speeds
    from core.synthesis.synthesize import steering_for

    job = load_dual_job(dual_job)
    problem = build_dual(job)
    data = float(np.median(clip_speeds(problem.clips, problem.train)))
    assert 0.3 < data < 3.0 and steering_for(problem) == SpeedSteering(data)  # the default: toward the data
    assert steering_for(problem, candidates=1) is None and steering_for(problem, 4, 2.0) == SpeedSteering(2.0, 4)
    layout = PoseLayout.for_nq(problem.humanoid.model.nq)
    for target in (0.0, 5.0):  # slower and faster than anything: the slowest, then the fastest draw
        env = make_dual_env(job, problem, num_envs=3, segments=0, seed=4, num_threads=1, init_noise=0.0)
        env.steering = SpeedSteering(target, 6)
        env.reset(seed=4)
        past = np.stack([features(env.history[i], problem.clips.fps) for i in range(3)]).astype(np.float32)
        draws, zs = problem.forecaster(past, 6, seed=env.forecast_seed, return_z=True)
        speeds = forecast_speeds(draws, layout)  # (6, 3)
        assert (speeds.max(axis=0) - speeds.min(axis=0) > 1e-3).all(), "the draws differ in speed"
        chosen = speeds.argmin(axis=0) if target == 0 else speeds.argmax(axis=0)
        np.testing.assert_allclose(env.z, zs[chosen, np.arange(3)], atol=1e-6)
        played = np.linalg.norm(np.diff(env.seg["qpos"][:, 1:, :2], axis=1), axis=2).mean(axis=1) * env.config.policy_fps
        np.testing.assert_allclose(played, forecast_speeds(draws[chosen, np.arange(3)][:, 1:], layout), rtol=0.05)


def test_synthesize_cli_steers_or_plays_one_draw_and_refuses_bad_values(dual_job, tmp_path):
    runs = {}
    for name, flags in {"steered": [], "one_draw": ["--candidates", "1"], "slow": ["--speed", "0"]}.items():
        out = tmp_path / f"{name}.npz"
        proc = core("synthesize", dual_job, "--seconds", 2, "--seed", 3, "--out", out, *flags)
        assert proc.returncode == 0, proc.stderr
        with np.load(out) as z:
            runs[name] = z["qpos"].copy()
    assert not np.allclose(runs["steered"], runs["one_draw"]) and not np.allclose(runs["steered"], runs["slow"])
    for flags, message in ((["--candidates", "0"], "--candidates must be at least 1"),
                           (["--speed", "-2"], "--speed must be a speed >= 0")):
        out = tmp_path / "bad.npz"
        proc = core("synthesize", dual_job, "--seconds", 1, "--out", out, *flags)
        assert proc.returncode != 0 and message in proc.stderr and not out.exists(), proc.stderr
