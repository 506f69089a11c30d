"""What kind of motion a clip is, from its root's speed: what a job's `"motion": "auto"` picks.

A clip that runs most of the time gets MOTION_SETTINGS["run"] (core.training): the residual
force's push capped and the feet kept from sliding, which a run needs and everything else
tracks worse with. "Running" is the gait ruler's (core.synthesis.gait.running_pairs): the
root faster than 2.2 m/s averaged over a second. The CMU locomotion runs (35_17, 35_21) run
in all their frames, the walks (35_02, the Bandai walk) in none, 38_03 (a walk into a jog in
a tight turn) in 35 %.

Session 30, 35_17, 10 minutes, one core per job, side by side, seed 0: "run" 73 / 42 mm on
16.8 % of body weight, skating 0.35 m/s (the reference's 0.34), against "general" 69 / 32 mm
on 27.1 %, 0.31. With sessions 25-26 (seeds 1, 2 on one core, seed 0 on both): the residual
force 6-10 points lower in all four pairs, world MPJPE -22 to +4 mm, root-relative 0 to +11.
"""
import numpy as np

RUN_SHARE = 0.5
"""A clip is a run when at least this share of its frame pairs is running."""
DETECT_FPS = 30.0
"""Rate the root's speed is measured at (the gait figures' and the policy's)."""


def running_share(clip):
    """Share (0..1) of a clip's frame pairs (at DETECT_FPS) in which its root runs; the clip is
    in metres, z up, its root the skeleton's first joint."""
    from .synthesis.gait import root_speeds, running_pairs

    clip = clip.resample(DETECT_FPS)
    root = clip.global_transforms()[1][:, 0]
    if len(root) < 2:
        return 0.0
    speed = root_speeds(root, DETECT_FPS)
    return float(running_pairs(speed, np.ones(len(speed), dtype=bool), DETECT_FPS).mean())


def motion_kind(clip):
    """"run" for a clip that runs (RUN_SHARE of its time or more), else "general"."""
    return "run" if running_share(clip) >= RUN_SHARE else "general"
