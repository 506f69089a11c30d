"""A stumbling runner slows to a walk: synthesis's guard against a running character's fall.

The CVAE continues the gait it is shown. From a run past it forecasts a run, even from a past
slowed down (the runs candidate's CVAE, 35_17's first second played at 0.4x, 1.18 m/s: its
forecasts run at 2.5 m/s, then 2.8 and 2.9), and the set's runs never slow to a walk, so a
synthesized run that goes wrong could only end in a fall and a restart (the character
popping up in a fresh pose). With the guard (core.synthesis.steering.SpeedSteering.run_guard_m),
a character moving faster than GUARD_SPEED_M_S whose root sinks to within that margin of the
fall line ends its segment there, and the next one is forecast from the stretch of a training
walk whose last pose best matches the character's (WalkMatcher: motion matching on the joint
angles and their velocities), placed where it stands and turned to its heading. One guard per
segment: the walk it starts is not cut again.

Measured on the runs candidate (phase 2f's best.pt, models/cmu_locomotion's lineage; 13
run starts among seeds 0-39 x 15 s): 7 falls, 7 runs without one, running 87 % of the time
without the guard; with it, 0.10 m above the fall line, 1 fall, 12 without, running 32 % (13
guards), the residual force 140 N on average against 172; margins of 0.05 / 0.08 m: 3 / 2
falls, running 60 / 51 %. The walks are untouched (seeds 0, 2, 3, 4 x 600 s: no guard; seed 1,
a run start, 0 falls against 1 when its run fell at 158 s: it now runs 9 s, then walks).
Tried and dropped: guarding on the root's height below its reference instead of the fall
line (a run's bob puts a faller's 0.12-0.15 m within a non-faller's 0.15-0.21: at 0.10 m, 0
falls but running 13 %; at 0.12, 3 falls and 32 %), forecasting the next run from the best-
matching run stretch (4 falls), slowing the run down (the CVAE runs again), a walk at a
boundary after a segment run slower than 0.7-0.8x its reference (no gain).
"""
import numpy as np

from ..kinematic.poses import moved_to, root_start
from .gait import root_speeds
from .steering import clip_speeds

GUARD_SPEED_M_S = 1.6
"""A character whose root moved faster than this over the last GUARD_WINDOW_FRAMES is running,
and a training clip slower than this on average is a walk (the bundled set's walks average
0.51-1.58 m/s, but for 38_03, a walk that breaks into a run, at 1.90; its runs 2.95-3.35). A
stumbling run slows below 2.2 m/s (what the gait figures call running) before it falls: with
2.2, 4 of 13 run starts still fell within 15 s, against 1 with 1.6
(`git show ae036d3:models/candidates/cmu_locomotion_runs/README.md`)."""
GUARD_WINDOW_FRAMES = 10
"""Frames (a third of a second at 30 Hz) the running speed is averaged over."""
MATCH_VELOCITY_WEIGHT_S2 = 1.0 / 300.0
"""Weight of the joint velocities' squared error (rad/s) against the angles' (rad) in the
match: an error of 1 rad/s counts as much as one of 0.058 rad (3.3 degrees)."""


def is_running(history, fps):
    """history (F >= 2, nq) qpos at `fps` Hz -> bool: its root's mean horizontal speed over
    its last GUARD_WINDOW_FRAMES frames is above GUARD_SPEED_M_S."""
    return float(root_speeds(history[-GUARD_WINDOW_FRAMES:], fps).mean()) > GUARD_SPEED_M_S


class WalkMatcher:
    """Every `past`-frame stretch of the walks among a set of clips, and the one to continue a
    character's motion from.

        matcher = WalkMatcher.of(clips, train_indices, past=30)   # None: no walk in the clips
        walk = matcher.past_for(simulated_past)                   # (p, nq), placed at the character
    """

    def __init__(self, qpos_clips, fps, past):
        """qpos_clips: list of (F_c, nq) unlifted qpos of the walks; fps: their rate (Hz)."""
        self.clips, self.fps, self.past = qpos_clips, float(fps), int(past)
        ends = [(c, e) for c, q in enumerate(qpos_clips) for e in range(self.past, q.shape[0] + 1)]
        if not ends:
            raise ValueError(f"no walk is {self.past} frames long")
        self.ends = np.array(ends)
        last = np.array([qpos_clips[c][e - 1, 7:] for c, e in ends])
        prev = np.array([qpos_clips[c][e - 2, 7:] for c, e in ends])
        self.angles, self.velocities = last, (last - prev) * self.fps  # (S, H) rad, rad/s

    @classmethod
    def of(cls, clips, indices, past):
        """The matcher of the walks (mean root speed below GUARD_SPEED_M_S, at least `past`
        frames long) among `clips` (ClipData) named by `indices`; None when there is none."""
        walks = [clips.qpos[i] for i, speed in zip(indices, clip_speeds(clips, indices))
                 if clips.qpos[i].shape[0] >= past and speed < GUARD_SPEED_M_S]
        return cls(walks, clips.fps, past) if walks else None

    def past_for(self, history):
        """history (>= 2, nq) a character's unlifted qpos at the clips' rate -> the walk stretch
        (p, nq) whose last frame's joint angles and velocities are nearest the character's last
        frame's, moved so that its last root stands where the character's does, facing its way."""
        angles = history[-1, 7:]
        velocities = (history[-1, 7:] - history[-2, 7:]) * self.fps
        cost = (((self.angles - angles) ** 2).sum(axis=1)
                + MATCH_VELOCITY_WEIGHT_S2 * ((self.velocities - velocities) ** 2).sum(axis=1))
        c, end = self.ends[int(np.argmin(cost))]
        return moved_to(self.clips[c][end - self.past:end], *root_start(history[-1]))
