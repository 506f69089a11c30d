"""Gait figures of a synthesis result, on a made-up walk whose answers are known: a root on a
circle, a foot that slides, a restart that jumps."""
import numpy as np
import pytest

from core.kinematic.poses import yaw_quat
from core.rotations import quat_mul
from core.synthesis.gait import gait_figures, moving_pairs


def circle_walk(frames=301, fps=30.0, speed=1.2, radius=3.0, restart_at=None):
    """A root walking a left circle, its frame tilted like Bandai's (x up the spine)."""
    t = np.arange(frames) / fps
    angle = speed * t / radius
    qpos = np.zeros((frames, 7))
    qpos[:, 0], qpos[:, 1], qpos[:, 2] = radius * np.sin(angle), radius * (1 - np.cos(angle)), 0.9
    x_up = np.array([np.cos(-np.pi / 4), 0.0, np.sin(-np.pi / 4), 0.0])  # -90 degrees about y
    qpos[:, 3:7] = quat_mul(yaw_quat(angle), np.broadcast_to(x_up, (frames, 4)))
    body_pos = np.zeros((frames, 2, 3))
    body_pos[:, 0, 0] = 0.05 * t  # foot 0: always down, sliding at 0.05 m/s
    body_pos[:, 1, 0] = 5.0 * t  # foot 1: always in the air, fast
    contact = np.zeros((frames, 2), dtype=bool)
    contact[:, 0] = True
    restarts = []
    if restart_at is not None:
        qpos[restart_at + 1:, :2] += 50.0  # the restart puts the character somewhere else
        body_pos[restart_at + 1:, :, :2] += 50.0
        qpos[restart_at + 1:, 3:7] = quat_mul(yaw_quat(np.full(frames - restart_at - 1, 2.0)), qpos[restart_at + 1:, 3:7])
        restarts = [restart_at]
    return {"qpos": qpos, "fps": fps, "body_pos": body_pos, "foot_contact": contact, "foot_index": np.array([0, 1]),
            "restart_frames": np.array(restarts, dtype=np.int64)}


@pytest.mark.parametrize("restart_at", [None, 150])
def test_speed_turning_and_skating_of_a_known_walk(restart_at):
    fig = gait_figures(circle_walk(restart_at=restart_at))
    assert fig["speed_m_s"] == pytest.approx(1.2, rel=1e-3)
    assert fig["net_turn_rad_s"] == pytest.approx(0.4, rel=1e-3), "1.2 m/s on a 3 m circle, to the left"
    assert fig["yaw_rate_rad_s"] == pytest.approx(0.4, rel=1e-3)
    assert fig["foot_skating_m_s"] == pytest.approx(0.05, rel=1e-6), "only the foot on the floor counts"


def test_a_restart_is_not_motion():
    assert list(moving_pairs(5, [2])) == [True, True, False, True]
    assert moving_pairs(3, [2]).all(), "a restart after the last frame spans no pair"
    still = circle_walk(frames=2, restart_at=0)
    assert gait_figures(still) == {"speed_m_s": 0.0, "net_turn_rad_s": 0.0, "yaw_rate_rad_s": 0.0,
                                   "foot_skating_m_s": 0.0}
