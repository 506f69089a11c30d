"""Speed steering of synthesis (core.synthesis.steering): the choice among K forecasts, and
its settings. Steering a real synthesis: tests/test_synthesis.py (it has the tiny dual job)."""
import numpy as np
import pytest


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


@pytest.mark.parametrize("speed, candidates, max_tempo, message", [
    (float("nan"), 8, 1.3, "finite"), (-1.0, 8, 1.3, ">= 0"), (1.0, 0, 1.3, "whole number >= 1"),
    (1.0, 2.5, 1.3, "whole number"), (1.0, 8, 0.9, "max_tempo must be a number from 1"),
    (1.0, 8, float("inf"), "max_tempo"), (1.0, 8, 3.5, "from 1 to 3")])
def test_steering_refuses_a_meaningless_setting(speed, candidates, max_tempo, message):
    from core.synthesis.steering import SpeedSteering

    with pytest.raises(ValueError, match=message):
        SpeedSteering(speed, candidates, max_tempo)


def test_tempo_speeds_up_a_slow_forecast_only_and_only_up_to_its_ceiling():
    from core.kinematic.poses import PoseLayout
    from core.synthesis.steering import SpeedSteering

    layout = PoseLayout.for_nq(35)
    feats = np.zeros((10, layout.dim))
    feats[:, layout.vel.start] = 1.0  # walks forward at 1 m/s
    assert SpeedSteering(1.2, max_tempo=1.3).tempo(feats, layout) == pytest.approx(1.2)
    assert SpeedSteering(2.0, max_tempo=1.3).tempo(feats, layout) == pytest.approx(1.3)
    assert SpeedSteering(0.8, max_tempo=1.3).tempo(feats, layout) == 1.0  # never slowed down
    assert SpeedSteering(2.0, max_tempo=1.0).tempo(feats, layout) == 1.0
    assert SpeedSteering(2.0).tempo(np.zeros((10, layout.dim)), layout) == 1.0  # standing still stays still


def test_a_quickened_forecast_covers_the_same_path_in_less_time():
    from core.kinematic.poses import PoseLayout, to_qpos
    from core.synthesis.steering import quickened

    layout = PoseLayout.for_nq(35)
    f, fps = 12, 30.0
    feats = np.zeros((f, layout.dim))
    feats[:, layout.height] = 0.9
    feats[:, layout.rot6] = [1, 0, 0, 0, 1, 0]  # upright
    feats[:, layout.vel.start] = np.linspace(0.8, 1.4, f)  # speeding up, m/s
    feats[:, layout.yaw_rate] = 0.3  # turning left, rad/s
    feats[:, layout.hinges] = np.arange(f)[:, None] * 0.01  # every hinge ramps 0.01 rad a frame
    fast = quickened(feats, 1.5, layout)
    assert fast.shape == (8, layout.dim)  # floor(12 / 1.5)
    # frame k of the fast one (1-based) is the forecast at k * 1.5 frames, i.e. index 1.5 k - 1
    np.testing.assert_allclose(fast[:, layout.hinges][:, 0], (np.arange(1, 9) * 1.5 - 1) * 0.01)
    np.testing.assert_allclose(fast[:, layout.yaw_rate], 0.45)
    slow_q, fast_q = to_qpos(feats, fps, [0.0, 0.0], 0.0), to_qpos(fast, fps, [0.0, 0.0], 0.0)
    np.testing.assert_allclose(fast_q[-1, :2], slow_q[-1, :2], atol=0.01)  # the same place, 8 frames not 12
    np.testing.assert_allclose(fast_q[-1, 3:7], slow_q[-1, 3:7], atol=1e-6)  # facing the same way
    np.testing.assert_array_equal(quickened(feats, 1.0, layout), feats)
    from core.synthesis.steering import SpeedSteering
    np.testing.assert_array_equal(SpeedSteering(0.5).played(feats, layout), feats)  # fast enough: as drawn
    np.testing.assert_allclose(SpeedSteering(5.0, max_tempo=1.5).played(feats, layout), fast)


def test_straightening_offsets_a_forecasts_yaw_rate_against_the_drift_within_its_cap():
    from core.kinematic.poses import PoseLayout
    from core.synthesis.steering import DEFAULT_STRAIGHTEN, MAX_TURN_CORRECTION, SpeedSteering

    layout = PoseLayout.for_nq(35)
    feats = np.zeros((10, layout.dim))
    feats[:, layout.vel.start] = 2.0  # fast enough: not quickened
    feats[:, layout.yaw_rate] = 0.05
    assert SpeedSteering(1.0).straighten == DEFAULT_STRAIGHTEN > 0  # on by default
    steer = SpeedSteering(1.0, straighten=2.0)
    assert steer.turn_correction(0.06) == pytest.approx(0.12)
    assert steer.turn_correction(-0.5) == -MAX_TURN_CORRECTION  # a tight turn is not undone at once
    np.testing.assert_allclose(steer.played(feats, layout, 0.06)[:, layout.yaw_rate], 0.05 - 0.12)
    np.testing.assert_array_equal(steer.played(feats, layout, 0.0), feats)
    np.testing.assert_array_equal(SpeedSteering(1.0, straighten=0.0).played(feats, layout, 0.06), feats)  # off
    assert feats[0, layout.yaw_rate] == 0.05  # the draw itself is left as it was
    for bad in (-1.0, float("nan"), 11.0):
        with pytest.raises(ValueError, match="straighten must be a gain from 0"):
            SpeedSteering(1.0, straighten=bad)


def test_the_drift_average_follows_a_steady_turn_across_the_wrap_and_forgets_a_restart():
    from core.synthesis.steering import DriftAverage

    drift = DriftAverage(2, time_s=20.0)
    heading = np.array([3.0, 0.0])  # character 0 starts near +pi: its turn wraps to -pi
    for k in range(60):  # 60 segments of 2 s: character 0 turns 0.1 rad/s left, 1 0.05 right
        drift.segment_start(0, np.angle(np.exp(1j * heading[0])), 2.0 * k)
        drift.segment_start(1, heading[1], 2.0 * k)
        heading += [0.2, -0.1]
    np.testing.assert_allclose(drift.value, [0.1, -0.05], rtol=0.01)  # 1 - exp(-59 * 2 / 20): 99.7 %
    before = drift.value.copy()
    drift.segment_start(0, 1.0, 120.0, restarted=True)  # a fall: the get-up's jump in heading is no turn
    drift.segment_start(0, 1.0, 122.0)  # then 2 s straight
    np.testing.assert_allclose(drift.value[0], before[0] * np.exp(-2.0 / 20.0))
