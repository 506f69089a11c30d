"""Gait figures of a synthesis result, on a made-up walk whose answers are known: a root on a
circle, a foot that slides, a restart that jumps."""
import numpy as np
import pytest

from core.kinematic.poses import yaw_quat
from core.rotations import quat_mul
from core.synthesis.gait import FIGURES, SLIP, foot_sides, gait_figures, moving_pairs, pooled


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
    assert gait_figures(still) == dict.fromkeys(FIGURES, 0.0)


def test_stance_from_foot_heights_names_the_feet():
    run = circle_walk()
    del run["foot_contact"]
    h = np.full((run["qpos"].shape[0], 2), 0.3)
    h[:, 0] = 0.005  # foot 0 always down; foot 1 down in the first third of the frames
    h[:100, 1] = 0.01
    run.update(foot_height=h, body_names=["RightFoot", "LeftFoot"])
    fig = gait_figures(run)
    assert fig["stance_right_pct"] == pytest.approx(100.0)
    assert fig["stance_left_pct"] == pytest.approx(100.0 * 100 / 301)
    assert fig["foot_skating_m_s"] == pytest.approx(
        (0.05 * 300 + 5.0 * 99) / 399, rel=1e-6), "both feet count while down"


def test_foot_sides():
    assert foot_sides(["lFoot", "rFoot", "LeftFoot", "Foot_R", "l_ankle", "foot"]) == [
        "left", "right", "left", "right", "left", None]


def test_clip_gait_of_cmu_walks_on_the_humanoid():
    """The mocap ruler (core gait) on real CMU walks: their speed, straight path, and both
    feet standing about as often (the feet are built from frames where each is flat)."""
    from core.kinematic.dataset import clipset_data
    from core.mocap.clipset import load_clipset
    from core.synthesis.gait import clip_run
    from conftest import ROOT

    path = ROOT / "models" / "cmu_locomotion" / "clips.npz"  # the shipped model's clips, packed
    data = clipset_data(load_clipset(path), path, ["35_01.bvh", "35_02.bvh"])
    figs = [gait_figures(clip_run(data.humanoid, q, data.fps), data.humanoid) for q in data.qpos]
    for f in figs:
        assert 1.0 < f["speed_m_s"] < 1.4
        assert abs(f["net_turn_rad_s"]) < 0.1
        assert 40 < f["stance_left_pct"] < 80 and 25 < f["stance_right_pct"] < 80
        assert f["foot_skating_m_s"] < 0.5
        assert 0.1 < f[SLIP] < 0.5
    assert SLIP not in gait_figures(clip_run(data.humanoid, data.qpos[0], data.fps)), "no humanoid, no slip"
    without = {k: v for k, v in figs[1].items() if k != SLIP}
    assert SLIP in pooled(figs, [1, 1]) and SLIP not in pooled([figs[0], without], [1, 1])

    # By hand: one standing pose held still slips 0; moved 1 cm a frame (30 Hz) it slips 0.3 m/s
    q = data.qpos[0][np.argmin(clip_run(data.humanoid, data.qpos[0], data.fps)["foot_height"].min(axis=1))]
    still = np.repeat(q[None], 10, axis=0)
    assert gait_figures(clip_run(data.humanoid, still, 30.0), data.humanoid)[SLIP] == pytest.approx(0.0, abs=1e-9)
    moved = still.copy()
    moved[:, 0] += 0.01 * np.arange(10)
    assert gait_figures(clip_run(data.humanoid, moved, 30.0), data.humanoid)[SLIP] == pytest.approx(0.3, rel=1e-6)


def test_running_share_counts_the_time_spent_above_a_run_s_pace():
    walk_then_run = circle_walk(frames=301, speed=1.2, radius=50.0)
    q = walk_then_run["qpos"]
    q[150:, 0] = q[150, 0] + 3.2 * np.arange(151) / 30.0  # from frame 150 on: 3.2 m/s straight ahead
    q[150:, 1] = q[150, 1]
    fig = gait_figures(walk_then_run)
    assert fig["running_pct"] == pytest.approx(50.0, abs=4.0), "half the time, give or take the 1 s average"
    assert fig["walk_speed_m_s"] == pytest.approx(1.2, rel=0.02), "the walk's own pace, the run left out"
    assert gait_figures(circle_walk(speed=1.9))["running_pct"] == 0.0, "a brisk walk is no run"
    short = gait_figures(circle_walk(frames=10, speed=3.2, radius=50.0))  # a third of the 1 s window
    assert short["running_pct"] == 100.0 and short["walk_speed_m_s"] == 0.0
    restarted = circle_walk(speed=3.0, restart_at=150)
    assert gait_figures(restarted)["running_pct"] == 100.0, "the restart's jump is not a sprint, and no gap"
    assert gait_figures(restarted)["walk_speed_m_s"] == 0.0, "no walking at all"
