"""Glitches in motion capture: a joint whose rotation jumps faster than a body can turn it.

Solved marker data now and then flips a limb for a few frames (CMU 05_06: the right femur
turns 102-180 degrees between single 120 Hz frames and back, the knee moving at 9-13 m/s).
A physics policy cannot follow that, and every training on the clip broke down there.

    clip, repairs = repair_glitches(clip, RepairConfig())
    repairs   # [Repair(joint="rfemur", start=165, stop=175, peak_deg_s=21540.0), ...]

Per joint, frames are walked in order against the last good frame g: frame t is good when
its rotation is within max_joint_speed_deg_s * (t - g) / fps of frame g's (geodesic angle of
the joint's local rotation). The frames between two good frames are bad: their angles are
replaced by a linear blend of the good frames' (per degree of freedom, on the nearest 2 pi
branch). A bad run longer than max_gap_s is taken as real motion, not repaired: the next
frame after g becomes the new anchor. Root translation is never touched.
"""
import dataclasses

import numpy as np

from .clip import Clip, Motion


@dataclasses.dataclass(frozen=True)
class RepairConfig:
    """The job config's `repair` section."""

    enabled: bool = True
    """Repair glitches before the humanoid and the reference are built from the clip."""
    max_joint_speed_deg_s: float = 1800.0
    """Fastest a joint turns (degrees per second of its local rotation). Human joints stay
    well under it (a kick's knee ~1000 deg/s; a pirouette's pelvis ~500 deg/s); the flips are
    10-20 times faster."""
    max_gap_s: float = 0.25
    """Longest glitch repaired; a longer jump is kept as real motion."""

    def __post_init__(self):
        from ..config_util import ConfigError

        if self.max_joint_speed_deg_s <= 0 or self.max_gap_s <= 0:
            raise ConfigError("repair.max_joint_speed_deg_s and repair.max_gap_s must be positive")


@dataclasses.dataclass(frozen=True)
class Repair:
    joint: str
    start: int
    """First replaced frame."""
    stop: int
    """One past the last replaced frame (the good frame the blend ends on)."""
    peak_deg_s: float
    """The fastest step into the glitch, degrees per second."""

    def to_dict(self):
        return dataclasses.asdict(self)


def _step_angles(rot, anchor):
    """Geodesic angle (rad) between rotations rot (k, 3, 3) and anchor (3, 3)."""
    rel = np.einsum("ba,kbc->kac", anchor, rot)
    return np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))


def _bad_runs(rot, fps, max_speed, max_gap):
    """[(start, stop)] frames to replace for one joint's local rotations rot (frames, 3, 3)."""
    runs, g, t, n = [], 0, 1, rot.shape[0]
    max_gap_frames = max(1, int(round(max_gap * fps)))
    # The steps between neighbouring frames, all at once: most frames are no glitch, and
    # testing them one by one took ~1 s per 120 Hz clip (the synthesizer's load time).
    rel = np.einsum("kba,kbc->kac", rot[:-1], rot[1:])
    step = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
    fast = np.flatnonzero(step > max_speed / fps + 1e-9)  # the neighbour steps that are too fast
    while t < n:
        if t == g + 1 and step[g] <= max_speed / fps + 1e-9:
            k = np.searchsorted(fast, g)  # skip to the next too-fast step (or the end)
            g = int(fast[k]) if k < fast.size else n - 1
            t = g + 1
            continue
        if _step_angles(rot[t:t + 1], rot[g])[0] <= max_speed * (t - g) / fps + 1e-9:
            if t - g > 1:
                runs.append((g + 1, t))
            g, t = t, t + 1
        elif t - g > max_gap_frames:  # too long to be a glitch: real motion, re-anchor
            g, t = g + 1, g + 2
        else:
            t += 1
    return runs


def repair_glitches(clip, config=None):
    """(repaired Clip, [Repair]) of `clip`; the clip itself is not changed."""
    config = config or RepairConfig()
    if not config.enabled or clip.frames < 3:
        return clip, []
    local = clip.local_rotations()
    angles = clip.motion.angles.copy()
    max_speed = np.deg2rad(config.max_joint_speed_deg_s)
    repairs = []
    for j, joint in enumerate(clip.skeleton.joints):
        dofs = clip.skeleton.dof_slices[j]
        if dofs.stop - dofs.start == 0:
            continue
        for start, stop in _bad_runs(local[:, j], clip.fps, max_speed, config.max_gap_s):
            a, b = angles[start - 1, dofs], angles[stop, dofs]
            b = a + np.mod(b - a + np.pi, 2 * np.pi) - np.pi  # the nearest branch: no extra turn
            w = (np.arange(start, stop) - (start - 1)) / (stop - (start - 1))
            angles[start:stop, dofs] = a + w[:, None] * (b - a)
            jump = _step_angles(local[start:start + 1, j], local[start - 1, j])[0]
            repairs.append(Repair(joint.name, int(start), int(stop), float(np.degrees(jump) * clip.fps)))
    if not repairs:
        return clip, []
    motion = Motion(angles=angles, translations=clip.motion.translations.copy())
    return Clip(clip.skeleton, motion, clip.fps, clip.source, clip.up_axis, clip.units, clip.scale), repairs
