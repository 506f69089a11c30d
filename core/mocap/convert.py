"""From a file's units and axes to metres and z up, with detection of both."""
import numpy as np

from ..errors import MocapFormatError
from .clip import Clip, Joint, Motion, Skeleton

UNITS_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.0254 / 0.45}
"""Metres per unit; 'cmu' is the CMU/Acclaim unit (1/0.45 inch) that cgspeed's BVH files keep."""
TYPICAL_HEIGHT_M = 1.7
UP_TO_Z = {
    "z": np.eye(3),
    # Y up, Z forward -> Z up, -Y forward (Blender's and MuJoCo's front view looks along +Y).
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}


def sample_frames(frames, n=9):
    """Up to n frame indices spread over the clip."""
    return np.unique(np.linspace(0, frames - 1, min(n, frames)).astype(int))


def _bone_extent(clip):
    """(3,) summed |bone vector| per axis over a few posed frames, in file units."""
    sub = _subclip(clip, sample_frames(clip.frames))
    pos = sub.joint_positions()
    parents = np.array([j.parent for j in clip.skeleton.joints])
    kids = parents >= 0
    return np.abs(pos[:, kids] - pos[:, parents[kids]]).sum(axis=(0, 1))


def _subclip(clip, frames):
    m = Motion(angles=clip.motion.angles[frames], translations=clip.motion.translations[frames])
    return Clip(clip.skeleton, m, clip.fps, clip.source)


def detect_up_axis(clip):
    """'y' or 'z': the axis along which the posed bones stack most (legs and spine)."""
    ext = _bone_extent(clip)
    return "z" if ext[2] > ext[1] else "y"


def detect_units(clip, up_axis):
    """The unit of UNITS_M that makes the posed figure closest to a typical human height."""
    sub = _subclip(clip, sample_frames(clip.frames))
    axis = {"y": 1, "z": 2}[up_axis]
    pts = np.concatenate([sub.joint_positions(), sub.end_site_positions()], axis=1)[..., axis]
    height = float(np.median(pts.max(axis=1) - pts.min(axis=1)))
    if not height > 0:
        raise MocapFormatError(clip.source, "the skeleton has no height: all joints lie at one level")
    return min(UNITS_M, key=lambda u: abs(np.log(height * UNITS_M[u] / TYPICAL_HEIGHT_M)))


def to_metres_z_up(clip, up_axis="auto", units="auto"):
    """The clip in metres with z up; `clip` holds file units/axes. Returns a new Clip."""
    if up_axis == "auto":
        up_axis = detect_up_axis(clip)
    if up_axis not in UP_TO_Z:
        raise ValueError(f"up_axis must be 'auto', 'y' or 'z', not {up_axis!r}")
    if isinstance(units, (int, float)):
        scale, units = float(units), f"{float(units)} m"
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
