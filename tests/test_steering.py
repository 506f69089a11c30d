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


@pytest.mark.parametrize("speed, candidates, message", [
    (float("nan"), 8, "finite"), (-1.0, 8, ">= 0"), (1.0, 0, "whole number >= 1"), (1.0, 2.5, "whole number")])
def test_steering_refuses_a_meaningless_setting(speed, candidates, message):
    from core.synthesis.steering import SpeedSteering

    with pytest.raises(ValueError, match=message):
        SpeedSteering(speed, candidates)
