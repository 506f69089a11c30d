"""How a synthesized character walks, from its root and feet: the figures that show a crowd's
defects (shuffling, walking in circles, skating feet) that falls and speed alone do not.

A synthesis result restarts after each fall (`restart_frames`); the jump across a restart is
not motion, so the frame pairs that span one are left out of every figure.
"""
import numpy as np

from ..evaluate import foot_skating
from ..kinematic.poses import heading


def moving_pairs(frames, restart_frames):
    """(F - 1,) bool: frame pair (k, k + 1) is motion, not the jump of a restart after frame k."""
    ok = np.ones(frames - 1, dtype=bool)
    r = np.asarray(restart_frames, dtype=int)
    ok[r[(r >= 0) & (r < frames - 1)]] = False
    return ok


def gait_figures(run):
    """{speed_m_s, net_turn_rad_s, yaw_rate_rad_s, foot_skating_m_s} of a synthesis result.

    speed: mean horizontal root speed; net_turn: signed mean turning (+ is to the left, about
    world z); yaw_rate: median |turning| per frame pair (jitter shows here, not in the net);
    foot_skating: mean horizontal speed of a foot that touches the floor in both frames.
    """
    qpos, fps = run["qpos"], float(run["fps"])
    ok = moving_pairs(qpos.shape[0], run.get("restart_frames", ()))
    if not ok.any():
        return {"speed_m_s": 0.0, "net_turn_rad_s": 0.0, "yaw_rate_rad_s": 0.0, "foot_skating_m_s": 0.0}
    speed = np.linalg.norm(np.diff(qpos[:, :2], axis=0), axis=1)[ok] * fps
    # The twist about world z: well defined whatever the root frame's axes are (Bandai's x
    # points up the spine), as long as the body is not upside down.
    quat = qpos[:, 3:7] / np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    turn = np.angle(np.exp(1j * np.diff(heading(quat))))[ok] * fps  # wrapped to (-pi, pi]
    skate = foot_skating(run, fps, pairs=ok)
    return {"speed_m_s": float(speed.mean()), "net_turn_rad_s": float(turn.mean()),
            "yaw_rate_rad_s": float(np.median(np.abs(turn))), "foot_skating_m_s": skate}
