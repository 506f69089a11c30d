"""From a file's units and axes to metres and z up, with detection of both.

Detection looks at the posed figure (a few frames spread over the clip), not at the rest
pose: some files (e.g. pybvh's bvh_test3) have a Y-up skeleton that the root rotation
stands up along Z. Only the largest part of the skeleton that is held together by rigid
bones counts, so that a joint which travels away from its parent (Bandai's files put the
travel on `Hips` below a fixed `joint_Root`) does not pass for the figure's height.
"""
import numpy as np

from ..errors import MocapFormatError
from .clip import Clip, Joint, Motion, Skeleton

UNITS_M = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.0254 / 0.45}
"""Metres per unit. 'cmu' is the CMU/Acclaim unit (1/0.45 inch) that cgspeed's BVH files keep;
'dm' is MakeHuman's unit."""
TYPICAL_HEIGHT_M = 1.7
HUMAN_HEIGHT_M = (1.0, 2.3)
"""Figure heights (metres, posed, median over frames) that pass without a note: a child to a
tall adult; outside it the file is likely not to scale (a Mixamo export at twice the size)."""
UP_TO_Z = {
    "z": np.eye(3),
    # Y up, Z forward -> Z up, -Y forward (Blender's and MuJoCo's front view looks along +Y).
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}


def sample_frames(frames, n=9):
    """Up to n frame indices spread over the clip."""
    return np.unique(np.linspace(0, frames - 1, min(n, frames)).astype(int))


def subclip(clip, frames):
    m = Motion(angles=clip.motion.angles[frames], translations=clip.motion.translations[frames])
    return Clip(clip.skeleton, m, clip.fps, clip.source)


def rigid_part(clip, frames):
    """(joints,) bool: the largest set of joints connected by bones of constant length.

    A bone is rigid when its joint's local translation keeps its length over `frames`
    (within 1 %); joints with translation channels that move (travel, not a bone) cut the tree.
    """
    skel = clip.skeleton
    n = len(skel.joints)
    length = np.linalg.norm(clip.motion.translations[frames], axis=-1)  # (frames, joints)
    spread = length.max(axis=0) - length.min(axis=0)
    rigid = spread <= 0.01 * np.median(length, axis=0) + 1e-9
    group = np.arange(n)
    for i, j in enumerate(skel.joints):  # parents come first
        if j.parent >= 0 and rigid[i]:
            group[i] = group[j.parent]
    sizes = np.bincount(group, minlength=n)
    return group == np.argmax(sizes)


def _figure_points(clip, frames):
    """(frames, points, 3) joints and end sites of the rigid part of the figure."""
    sub = subclip(clip, frames)
    keep = rigid_part(clip, frames)
    rot, pos = sub.global_transforms()
    pts = [pos[:, keep]]
    for i, j in enumerate(clip.skeleton.joints):
        if keep[i] and j.end_sites:
            pts.append(pos[:, i:i + 1] + np.einsum("fab,eb->fea", rot[:, i], np.array(j.end_sites)))
    return np.concatenate(pts, axis=1)


def _extent(clip):
    """(3,) median over sampled frames of the figure's bounding-box size, file units."""
    pts = _figure_points(clip, sample_frames(clip.frames))
    return np.median(pts.max(axis=1) - pts.min(axis=1), axis=0)


def detect_up_axis(clip):
    """'y' or 'z': the axis along which the posed figure is tallest (x is never up)."""
    ext = _extent(clip)
    return "z" if ext[2] > ext[1] else "y"


def detect_units(clip, up_axis):
    """The unit of UNITS_M that makes the posed figure closest to a typical human height."""
    height = float(_extent(clip)[{"y": 1, "z": 2}[up_axis]])
    if not height > 0:
        raise MocapFormatError(clip.source, "the skeleton has no height: all joints lie at one level")
    return min(UNITS_M, key=lambda u: abs(np.log(height * UNITS_M[u] / TYPICAL_HEIGHT_M)))


def figure_height_m(clip):
    """Height (metres) of the posed figure of a clip already in metres, z up (median over frames)."""
    return float(_extent(clip)[2])


def scale_note(clip):
    """None, or one line saying the figure's height is not a person's and how to import it to scale."""
    h = figure_height_m(clip)
    lo, hi = HUMAN_HEIGHT_M
    if lo <= h <= hi:
        return None
    return (f"{clip.source}: the figure is {h:.2f} m tall in {clip.units} (people are {lo:g}-{hi:g} m); if the "
            f"file is not to scale, import it with Scale {TYPICAL_HEIGHT_M / h:.3g} or a Target Height")


def rescaled(raw, clip, scale=1.0, target_height=None):
    """`clip` (raw converted by to_metres_z_up) made `scale` times larger, or `target_height`
    metres tall (which wins); the same clip when neither asks for a change."""
    if target_height is not None and not target_height > 0 or not scale > 0:
        raise ValueError(f"scale and target_height must be positive, got {scale} and {target_height}")
    factor = target_height / figure_height_m(clip) if target_height else scale
    if factor == 1.0:
        return clip
    return to_metres_z_up(raw, clip.up_axis, clip.scale * factor)


def to_metres_z_up(clip, up_axis="auto", units="auto"):
    """The clip in metres with z up; `clip` holds file units/axes. Returns a new Clip."""
    if up_axis == "auto":
        up_axis = detect_up_axis(clip)
    if up_axis not in UP_TO_Z:
        raise ValueError(f"up_axis must be 'auto', 'y' or 'z', not {up_axis!r}")
    if isinstance(units, (int, float)) and not isinstance(units, bool):
        if not units > 0:
            raise ValueError(f"units must be a positive number of metres per unit, not {units}")
        scale = float(units)
        # A number that is a named unit (an ASF's 'length 0.45' is CMU's) is reported by name.
        units = next((u for u, m in UNITS_M.items() if abs(m - scale) <= 1e-9 * m), f"{scale:g} m")
    else:
        if units == "auto":
            units = detect_units(clip, up_axis)
        if units not in UNITS_M:
            raise ValueError(f"units must be 'auto', a number of metres per unit, or one of {sorted(UNITS_M)}, not {units!r}")
        scale = UNITS_M[units]
    a = UP_TO_Z[up_axis]
    joints = [Joint(name=j.name, parent=j.parent, offset=scale * a @ j.offset,
                    dof_axes=(a @ j.dof_axes.T).T.reshape(-1, 3), dof_names=j.dof_names, limits=j.limits,
                    end_sites=[scale * a @ e for e in j.end_sites], has_translation=j.has_translation)
              for j in clip.skeleton.joints]
    motion = Motion(angles=clip.motion.angles, translations=scale * clip.motion.translations @ a.T)
    return Clip(Skeleton(joints), motion, clip.fps, clip.source, up_axis, units, scale)
