"""How a character walks, from its root and feet: the figures that show a crowd's defects
(shuffling, walking in circles, skating feet, limping) that falls and speed alone do not.
One ruler for synthesis results and for the mocap clips they learned from (`clip_run`), so
every target can be set relative to the data.

A synthesis result restarts after each fall (`restart_frames`); the jump across a restart is
not motion, so the frame pairs that span one are left out of every figure.

Stance: a foot is on the floor when the lowest point of its collision shapes is within
STANCE_HEIGHT_M of the floor. The floor is the median height of the lower foot (in walking and
running a foot is down in most frames), for simulation and mocap alike: the simulated floor
is z = 0 but mocap has no floor of its own, and one rule for both keeps them comparable.
Results without `foot_height` (older ones) fall back to the simulator's foot contacts.
"""
import re

import numpy as np

from ..evaluate import foot_skating
from ..kinematic.poses import heading

STANCE_HEIGHT_M = 0.02
"""A foot within this height of the floor stands on it (as core.evaluate.CONTACT_HEIGHT_M). On
CMU walks 1, 2 and 3 cm give stance 50 / 60 / 70 % and skating 0.24 / 0.35 / 0.60 m/s: a
looser ruler counts a foot coming down or rolling off as standing."""
RUN_SPEED_M_S = 2.2
"""A stretch is running when the root's speed averaged over RUN_WINDOW_S is above this: the CMU
locomotion walks average 0.5-1.9 m/s per clip (the fastest, 38_03, jogs in a tight turn), its
runs 2.95-3.35."""
RUN_WINDOW_S = 1.0
FIGURES = ("speed_m_s", "net_turn_rad_s", "yaw_rate_rad_s", "foot_skating_m_s", "stance_left_pct",
           "stance_right_pct", "running_pct", "walk_speed_m_s")
SLIP = "foot_slip_m_s"
"""The figure gait_figures adds when it is given the humanoid (box feet): what a standing foot's
lowest corner slides (core.evaluate.corner_slip), where foot_skating follows the ankle and so
also counts a foot rolling from heel to toe over the floor."""


def moving_pairs(frames, restart_frames):
    """(F - 1,) bool: frame pair (k, k + 1) is motion, not the jump of a restart after frame k."""
    ok = np.ones(frames - 1, dtype=bool)
    r = np.asarray(restart_frames, dtype=int)
    ok[r[(r >= 0) & (r < frames - 1)]] = False
    return ok


def foot_sides(names):
    """'left' / 'right' / None per foot name: lFoot, LeftFoot, Foot_L, l_foot, left_ankle..."""
    def side(n):
        for s, letter in (("left", "l"), ("right", "r")):
            if re.search(s, n, re.I) or re.match(rf"{letter}[A-Z_]", n) or re.search(rf"[_.]{letter}$", n, re.I):
                return s
        return None
    return [side(str(n)) for n in names]


def stance(run):
    """(F, n_feet) bool: each foot on the floor (see the module docstring)."""
    if "foot_height" not in run:
        return np.asarray(run["foot_contact"], dtype=bool)
    h = np.asarray(run["foot_height"], float)
    floor = float(np.median(h.min(axis=1)))
    return h < floor + STANCE_HEIGHT_M


def root_speeds(qpos, fps):
    """qpos (F, nq) at `fps` Hz -> (F - 1,) horizontal root speed of each frame pair, m/s."""
    return np.linalg.norm(np.diff(np.asarray(qpos)[:, :2], axis=0), axis=1) * fps


def running_pairs(speed, ok, fps):
    """(F - 1,) bool: frame pair k is running, its root speed (F - 1,) m/s averaged over
    RUN_WINDOW_S around it (moving pairs `ok` only) above RUN_SPEED_M_S."""
    # no wider than the pairs: np.convolve's "same" is as long as the longer of its two inputs
    width = min(max(1, int(round(RUN_WINDOW_S * fps))), len(speed))
    kernel = np.ones(width)
    total = np.convolve(np.where(ok, speed, 0.0), kernel, mode="same")
    count = np.convolve(ok.astype(float), kernel, mode="same")
    return total / np.maximum(count, 1.0) > RUN_SPEED_M_S


def gait_figures(run, humanoid=None):
    """{FIGURES} of a synthesis result (or a clip's `clip_run`); with `humanoid` (the one it
    was played on) and box feet, SLIP as well.

    speed: mean horizontal root speed; net_turn: signed mean turning (+ is to the left, about
    world z); yaw_rate: median |turning| per frame pair (jitter shows here, not in the net);
    foot_skating: mean horizontal speed of a foot that stands in both frames; stance_left /
    right_pct: % of frames each foot stands (the feet found by name, else the first is "left");
    running_pct: % of the time spent running (running_pairs); walk_speed: the mean speed of the
    rest (0 when it runs throughout), the figure to hold against the walks'; foot_slip: mean
    horizontal speed of the lowest box corner of a foot that stands in both frames.
    """
    qpos, fps = run["qpos"], float(run["fps"])
    ok = moving_pairs(qpos.shape[0], run.get("restart_frames", ()))
    if not ok.any():
        return dict.fromkeys(FIGURES, 0.0)
    all_speeds = root_speeds(qpos, fps)
    speed = all_speeds[ok]
    running = running_pairs(all_speeds, ok, fps)[ok]
    # The twist about world z: well defined whatever the root frame's axes are (Bandai's x
    # points up the spine), as long as the body is not upside down.
    quat = qpos[:, 3:7] / np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    turn = np.angle(np.exp(1j * np.diff(heading(quat))))[ok] * fps  # wrapped to (-pi, pi]
    down = stance(run)
    skate = foot_skating(dict(run, foot_contact=down), fps, pairs=ok)
    frames = np.concatenate([ok, [True]])  # a frame counts unless it ends before a restart's jump
    pct = 100.0 * down[frames].mean(axis=0)
    names = [run["body_names"][i] for i in run["foot_index"]] if "body_names" in run else [None] * len(pct)
    sides = foot_sides(names)
    left = sides.index("left") if "left" in sides else 0
    right = sides.index("right") if "right" in sides else min(1, len(pct) - 1)
    figures = {"speed_m_s": float(speed.mean()), "net_turn_rad_s": float(turn.mean()),
               "yaw_rate_rad_s": float(np.median(np.abs(turn))), "foot_skating_m_s": skate,
               "stance_left_pct": float(pct[left]), "stance_right_pct": float(pct[right]),
               "running_pct": float(100.0 * running.mean()),
               "walk_speed_m_s": float(speed[~running].mean()) if (~running).any() else 0.0}
    slip = None if humanoid is None else standing_slip(run, humanoid, down, ok)
    return figures if slip is None else {**figures, SLIP: slip}


def standing_slip(run, humanoid, down, ok):
    """Mean corner slip (m/s) of the feet over the moving frame pairs `ok` (F - 1,) in which a
    foot stands (`down` (F, feet)) at both frames; None when a foot is not a box."""
    from ..evaluate import box_foot_geoms, foot_slip

    geoms = box_foot_geoms(humanoid.model, [int(humanoid.body_ids[k]) for k in run["foot_index"]])
    if geoms is None:
        return None
    return foot_slip(humanoid.model, run["qpos"], geoms, down, float(run["fps"]), pairs=ok)


def clip_run(humanoid, qpos, fps):
    """A mocap clip in the layout gait_figures reads (qpos (F, nq) of the humanoid, as
    core.kinematic.dataset.load_clips gives): body positions and foot heights by kinematics."""
    import mujoco

    from ..evaluate import foot_geoms, foot_heights

    model, data = humanoid.model, mujoco.MjData(humanoid.model)
    plan = humanoid.plan
    foot_index = [k for k, p in enumerate(plan) if p.role == "foot"]
    geoms = foot_geoms(model, [int(humanoid.body_ids[k]) for k in foot_index])
    body_pos, heights = [], []
    for q in np.asarray(qpos, float):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        body_pos.append(data.xpos[humanoid.body_ids].copy())
        heights.append(foot_heights(model, data, geoms))
    return {"qpos": np.asarray(qpos, float), "fps": float(fps), "body_pos": np.array(body_pos),
            "foot_height": np.array(heights), "foot_index": np.array(foot_index, dtype=int),
            "body_names": [p.name for p in plan]}


def pooled(figures, weights):
    """Weighted mean of per-run figure dicts (e.g. clips by frame count); the yaw rate too
    (a mean of per-clip medians)."""
    w = np.asarray(weights, float) / np.sum(weights)
    keys = FIGURES + ((SLIP,) if all(SLIP in f for f in figures) else ())
    return {k: float(sum(wi * f[k] for wi, f in zip(w, figures))) for k in keys}
