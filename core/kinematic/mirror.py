"""Left-right mirror images of pose features: the same motion with the sides swapped.

    mirror = Mirror.of(humanoid, feats_of_some_clips)   # MirrorError if it has no two sides
    mirrored = mirror(feats)                            # (..., F, D) -> (..., F, D); mirror(mirror(f)) == f

What for (DataConfig.mirror): a kinematic policy learns the gait of the few takes it is
given, limp and all. The bundled CMU set's CVAE, continuing its own forecasts with no physics
(14 walkers x 40 segments, seed 0), stood on its right foot 60 % of the time and on its left
52 %, where its long training walks stand 52 / 56: the takes of subject 35 lean on one side,
and the model learned it. Training on each clip and its mirror image gives a model with no
side to prefer (and twice the windows, for a model that overfits). Mirroring at synthesis
time instead (a mirrored past forecast, the forecast mirrored back) does not work with a
model that never saw a mirrored take: from mirrored pasts that CVAE walked at 0.67 m/s
turning 0.3 rad/s. With the bundled control policy a mirrored CVAE met the stance target
but lost run starts (session 26, models/cmu_locomotion/README.md): not shipped.

The mirror is a reflection through the character's sagittal plane. In the humanoid's rest
frame (every body frame is world-aligned at rest, core.humanoid.plan) it is M = I - 2 s s^T,
with s the side axis (from the right bodies' rest positions to the left ones'). A joint's
rotation R(a1, q1) R(a2, q2) ... becomes M R M = R(-M a1, q1) R(-M a2, q2) ... on the
other side's joint, whose hinge axes are -M a up to sign: so each hinge angle moves to its
counterpart, negated where the axes are opposite. The root's features are in the heading
frame (core.kinematic.poses): the orientation L (heading removed) becomes M_h L M with M_h
the reflection of the heading frame's own side axis (the data's mean of L s), its velocity
M_h v, its yaw rate -yaw. Hinges are continuous angles: a moved sequence is put on the whole
turn its new joint's data lives on.
"""
import dataclasses
import re

import numpy as np

from .poses import PoseLayout, rot6_to_matrix

SIDE_SWAPS = tuple((pattern, swap, left) for left_pattern, left_swap, right_pattern, right_swap in (
    (r"^l(?=[a-zA-Z_.])", "r", r"^r(?=[a-zA-Z_.])", "l"),     # CMU lfemur, lFoot
    (r"^L(?=[a-zA-Z_.])", "R", r"^R(?=[a-zA-Z_.])", "L"),     # LFoot, L_foot
    (r"Left", "Right", r"Right", "Left"),                      # LeftFoot, mixamorig:LeftFoot
    (r"left", "right", r"right", "left"),
    (r"([_.])L$", r"\1R", r"([_.])R$", r"\1L"),                # Bandai Foot_L
    (r"([_.])l$", r"\1r", r"([_.])r$", r"\1l"),                # foot.l
) for pattern, swap, left in ((left_pattern, left_swap, True), (right_pattern, right_swap, False)))
"""(pattern, replacement, names the left side) of how a body's name names its side: the first
swap whose result is another body's name says the two are a pair, and which is the left."""
SYMMETRY_TOL_M = 0.03
"""Largest distance between a body's rest position and its counterpart's mirror image."""
AXIS_TOL = 1e-3
"""Largest |1 - |cos|| between a hinge's axis and its counterpart's mirrored axis."""


class MirrorError(ValueError):
    """The humanoid has no left-right symmetry to mirror (no sides, or sides that differ)."""


def counterpart(name, names):
    """(the body of the other side of `name` among `names`, whether `name` is the left one),
    or (name, False) for a body in the middle."""
    for pattern, swap, left in SIDE_SWAPS:
        other = re.sub(pattern, swap, name, count=1)
        if other != name and other in names:
            return other, left
    return name, False


@dataclasses.dataclass(frozen=True)
class Mirror:
    """The reflection of features of one humanoid (see the module docstring)."""

    layout: PoseLayout
    body_mirror: np.ndarray
    """(3, 3) M = I - 2 s s^T in the rest frame."""
    heading_mirror: np.ndarray
    """(3, 3) M_h, the same reflection of the heading frame."""
    perm: np.ndarray
    """(n_hinges,) the hinge whose angle each hinge takes."""
    sign: np.ndarray
    """(n_hinges,) +-1: negated where the two hinges' axes are opposite."""
    centre: np.ndarray
    """(n_hinges,) radians: the middle of each hinge's data, to put a moved angle on its turn."""

    @classmethod
    def of(cls, humanoid, feats):
        """The Mirror of a core.humanoid Humanoid; `feats`: [(F_i, D)] features of its clips
        (the heading frame's side axis and the hinges' turns are the data's). Raises
        MirrorError naming what is not symmetric."""
        import mujoco

        model = humanoid.model
        bodies = [p.name for p in humanoid.plan]
        pairs, left = {}, {}
        for b in bodies:
            pairs[b], left[b] = counterpart(b, bodies)
        sided = [b for b in bodies if pairs[b] != b]
        if not sided:
            raise MirrorError(f"no body of the humanoid names a side (left / right): {', '.join(bodies[:6])}...")
        rest = dict(zip(bodies, humanoid.rest_positions))
        side = sum(rest[b] - rest[pairs[b]] for b in sided if left[b])
        if np.linalg.norm(side) < 1e-6:
            raise MirrorError("the humanoid's left and right bodies lie on top of each other: no side axis")
        s = side / np.linalg.norm(side)
        body_mirror = np.eye(3) - 2.0 * np.outer(s, s)
        for b in bodies:
            off = np.linalg.norm(body_mirror @ rest[b] - rest[pairs[b]])
            if off > SYMMETRY_TOL_M:
                raise MirrorError(f"the humanoid is not left-right symmetric, its rest pose is not a mirror image "
                                  f"of itself: {b}'s mirror image is "
                                  f"{off * 1000:.0f} mm from {pairs[b]} (tolerance {SYMMETRY_TOL_M * 1000:.0f} mm)")
        hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        index = {model.joint(j).name: k for k, j in enumerate(hinges)}
        perm, sign = np.zeros(len(hinges), int), np.zeros(len(hinges))
        for k, j in enumerate(hinges):
            body = model.body(int(model.jnt_bodyid[j])).name
            name = model.joint(j).name
            other = pairs[body] + name[len(body):] if name.startswith(body) else name
            if other not in index:
                raise MirrorError(f"hinge {name} has no counterpart {other} on the other side")
            m = index[other]
            cos = float(-(body_mirror @ model.jnt_axis[hinges[m]]) @ model.jnt_axis[j])
            if abs(abs(cos) - 1.0) > AXIS_TOL:
                raise MirrorError(f"hinges {name} and {other} turn about axes that are not mirror images")
            perm[k], sign[k] = m, np.sign(cos)
        layout = PoseLayout.for_nq(model.nq)
        frames = np.concatenate([np.asarray(f, float) for f in feats])
        lateral = np.einsum("fij,j->fi", _local(frames, layout), s).mean(axis=0)
        lateral[2] = 0.0  # the heading frame's side axis lies in the floor's plane
        if np.linalg.norm(lateral) < 0.5:
            raise MirrorError("the humanoid's side axis is not horizontal in its clips: it does not stand up")
        n = lateral / np.linalg.norm(lateral)
        hinge_data = frames[:, layout.hinges]
        return cls(layout, body_mirror, np.eye(3) - 2.0 * np.outer(n, n), perm, sign, hinge_data.mean(axis=0))

    def __call__(self, feats):
        """feats (..., F, D) frames of a sequence (or (D,), one frame) -> the mirror image, float64."""
        out = np.array(feats, dtype=float)
        layout = self.layout
        local = self.heading_mirror @ _local(out, layout) @ self.body_mirror
        out[..., layout.rot6] = np.concatenate([local[..., :, 0], local[..., :, 1]], axis=-1)
        out[..., layout.vel] = out[..., layout.vel] @ self.heading_mirror.T
        out[..., layout.yaw_rate] *= -1.0
        moved = self.sign * out[..., layout.hinges][..., self.perm]
        # One whole turn per sequence (its mean's), not per frame: a shin's angles span up to
        # +-pi about their middle, and per frame they were cut in two, 2 pi apart (the same pose
        # kinematically, but a PD target a turn away in the simulator).
        mean = moved.mean(axis=-2, keepdims=True) if moved.ndim >= 2 else moved
        out[..., layout.hinges] = moved - 2 * np.pi * np.round((mean - self.centre) / (2 * np.pi))
        return out


def _local(feats, layout):
    """(..., 3, 3) root orientation without heading, from the rot6 features."""
    return rot6_to_matrix(np.asarray(feats, float)[..., layout.rot6])
