"""Plain data of a motion-capture clip: a skeleton, its motion and the frame rate.

Conventions, whatever the file was: metres, radians, world z up. Every joint's rest
orientation is the world frame (BVH and ASF both define the rest pose that way once the
ASF `axis` frames are folded into the DoF axes), so a joint's offset is simply the rest
vector from its parent's head to its own head.

A joint's local rotation at a frame is the product of its DoF rotations in order,
    R_local = R(axis_1, angle_1) @ R(axis_2, angle_2) @ ...
which is exactly how MuJoCo composes the hinge joints of one body. Forward kinematics:
    G_j = G_parent @ R_local_j,        p_j = p_parent + G_parent @ t_j,
where t_j is the joint's offset (or, for joints with translation channels, the channel value).
"""
from dataclasses import dataclass, field

import numpy as np

from ..rotations import chain_matrix


@dataclass
class Joint:
    """One joint of a skeleton (the head of a bone)."""

    name: str
    """Name as in the file."""
    parent: int
    """Index of the parent joint, -1 for the root."""
    offset: np.ndarray
    """(3,) rest vector from the parent's head to this joint's head, metres, world axes."""
    dof_axes: np.ndarray
    """(k, 3) unit rotation axes in composition order (see module docstring)."""
    dof_names: tuple
    """k names of the DoFs as the file calls them (e.g. 'Zrotation', 'rx')."""
    limits: np.ndarray = None
    """(k, 2) angle limits in radians from the file, or None when the file has none."""
    end_sites: list = field(default_factory=list)
    """Rest offsets (3,) of end points hanging off this joint (BVH End Site, ASF bone tail)."""
    has_translation: bool = False
    """True when the motion gives this joint a translation per frame (root, 6-channel joints)."""


@dataclass
class Skeleton:
    """A tree of joints, parents before children."""

    joints: list

    def __post_init__(self):
        self.index = {j.name: i for i, j in enumerate(self.joints)}
        starts = np.cumsum([0] + [len(j.dof_names) for j in self.joints])
        self.dof_slices = [slice(int(a), int(b)) for a, b in zip(starts[:-1], starts[1:])]

    @property
    def names(self):
        return [j.name for j in self.joints]

    @property
    def ndof(self):
        return self.dof_slices[-1].stop if self.joints else 0

    def children(self, i):
        return [k for k, j in enumerate(self.joints) if j.parent == i]

    def rest_positions(self):
        """(joints, 3) world head positions in the rest pose, metres."""
        pos = np.zeros((len(self.joints), 3))
        for i, j in enumerate(self.joints):
            pos[i] = j.offset if j.parent < 0 else pos[j.parent] + j.offset
        return pos


@dataclass
class Motion:
    """Per-frame values of a skeleton's DoFs."""

    angles: np.ndarray
    """(frames, skeleton.ndof) radians, unwrapped along time, in Skeleton.dof_slices order."""
    translations: np.ndarray
    """(frames, joints, 3) local translation of each joint (its offset where it has no channels)."""

    @property
    def frames(self):
        return self.angles.shape[0]


@dataclass
class Clip:
    """A skeleton, its motion and its frame rate, with where it came from."""

    skeleton: Skeleton
    motion: Motion
    fps: float
    source: str = ""
    up_axis: str = "y"
    """Up axis of the file (converted to z on load)."""
    units: str = "m"
    """Length unit of the file (converted to metres on load)."""
    scale: float = 1.0
    """Metres per file unit that was applied."""

    @property
    def frames(self):
        return self.motion.frames

    @property
    def duration_s(self):
        return self.frames / self.fps

    def local_rotations(self):
        """(frames, joints, 3, 3) local rotation of each joint."""
        f = self.frames
        out = np.empty((f, len(self.skeleton.joints), 3, 3))
        for i, j in enumerate(self.skeleton.joints):
            out[:, i] = chain_matrix(j.dof_axes.reshape(-1, 3), self.motion.angles[:, self.skeleton.dof_slices[i]])
        return out

    def global_transforms(self):
        """World rotations (frames, joints, 3, 3) and head positions (frames, joints, 3), metres."""
        local = self.local_rotations()
        rot = np.empty_like(local)
        pos = np.empty((self.frames, len(self.skeleton.joints), 3))
        for i, j in enumerate(self.skeleton.joints):
            t = self.motion.translations[:, i]
            if j.parent < 0:
                rot[:, i], pos[:, i] = local[:, i], t
            else:
                gp = rot[:, j.parent]
                rot[:, i] = gp @ local[:, i]
                pos[:, i] = pos[:, j.parent] + np.einsum("fab,fb->fa", gp, t)
        return rot, pos

    def joint_positions(self):
        """(frames, joints, 3) world joint (bone head) positions in metres, z up."""
        return self.global_transforms()[1]

    def end_site_positions(self):
        """(frames, n_end_sites, 3) world positions of all end sites, in joint order."""
        rot, pos = self.global_transforms()
        out = [pos[:, i] + rot[:, i] @ np.asarray(e) for i, j in enumerate(self.skeleton.joints) for e in j.end_sites]
        return np.stack(out, axis=1) if out else np.zeros((self.frames, 0, 3))

    def frame_range(self, start, stop=None):
        """The clip cut to frames [start, stop) (a view-free copy; same skeleton and rate)."""
        stop = start + 1 if stop is None else stop
        m = Motion(angles=self.motion.angles[start:stop].copy(), translations=self.motion.translations[start:stop].copy())
        return Clip(self.skeleton, m, self.fps, self.source, self.up_axis, self.units, self.scale)

    def height_m(self, frame=0):
        """Standing height estimate: vertical extent of joints and end sites at `frame`, metres."""
        one = self.frame_range(frame % self.frames)
        pts = np.concatenate([one.joint_positions()[0], one.end_site_positions()[0]])
        return float(pts[:, 2].max() - pts[:, 2].min())

    def resample(self, fps):
        """The same clip at another frame rate (linear in unwrapped angles and translations).

        Sample times are k / fps for k = 0, 1, ... up to the last frame's time; for integer
        ratios such as 120 -> 30 Hz the samples are exactly every n-th frame.
        """
        fps = float(fps)
        if fps <= 0:
            raise ValueError(f"fps must be positive, got {fps}")
        last_t = (self.frames - 1) / self.fps
        n = int(np.floor(last_t * fps + 1e-6)) + 1
        src = np.arange(n) * (self.fps / fps)
        lo = np.clip(np.floor(src + 1e-9).astype(int), 0, self.frames - 1)
        hi = np.minimum(lo + 1, self.frames - 1)
        w = np.clip(src - lo, 0.0, 1.0)
        lerp = lambda a: a[lo] + (a[hi] - a[lo]) * w.reshape((-1,) + (1,) * (a.ndim - 1))
        motion = Motion(angles=lerp(self.motion.angles), translations=lerp(self.motion.translations))
        return Clip(self.skeleton, motion, fps, self.source, self.up_axis, self.units, self.scale)

    def summary(self):
        """Plain-dict summary for `python -m core inspect`."""
        return {
            "source": self.source,
            "joints": len(self.skeleton.joints),
            "joint_names": self.skeleton.names,
            "channels": int(self.skeleton.ndof + 3 * sum(j.has_translation for j in self.skeleton.joints)),
            "dofs": int(self.skeleton.ndof),
            "end_sites": sum(len(j.end_sites) for j in self.skeleton.joints),
            "frames": int(self.frames),
            "fps": float(self.fps),
            "duration_s": float(self.duration_s),
            "height_m": round(self.height_m(), 4),
            "up_axis": self.up_axis,
            "units": self.units,
            "metres_per_unit": self.scale,
        }
