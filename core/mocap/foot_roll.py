"""Feet turned over in the data: the roll of a foot about its own length, put back.

A foot's joint positions (ankle, toes) say nothing about how far it is rolled about the line
between them, and mocap solvers lose that roll: in CMU 05_06 (the paper's ballet clip) both
feet are turned 160-180 degrees from their rest pose relative to the shin in 70-80 % of the
frames, the sole facing up, while ankle and toes are where they should be. A humanoid built
on that gets its foot boxes from a sole-up frame: its reference had a foot more than 2 cm
under the floor in 53 % of the frames (22 % once repaired), the paper humanoid's foot hinges
ran to -394..+264 degrees (-111..+87 repaired), and no policy played 05_06 to its end. 90_08,
90_11 and the backflip clip do the same; clean takes stay under 100 degrees (walks 20-45,
ballet 05_13 89, Bandai's runs 99), which no anatomical ankle exceeds.

Where a foot is turned more than ROLL_FROM_DEG from its rest pose, it is rolled about its
length by the angle that brings it closest to the rest pose (fully from ROLL_FULL_DEG,
ramped in between so the repair starts smoothly); elsewhere, and in every clean clip,
nothing changes. The repaired rotations are what the humanoid is built from and what its
reference tracks (plan_transforms, for core.reference.clip_qpos and
core.humanoid.builder.flat_foot_rotations);
the ankle, the toes and everything below them stay where the file has them.

A foot can also be levelled (HumanoidConfig.level_feet: level_rolls): rolled about its bone,
in every frame, so its sole faces the floor about the roll it has where it stands. It takes out
a roll that wanders (05_06's right foot); new imitation jobs level only such a foot
("auto": wandering_feet). Bench figures in docs/quality-history.md, sessions 27 and 30.
"""
import numpy as np

from ..rotations import axis_angle_matrix, chain_matrix

ROLL_FROM_DEG = 110.0
"""A foot turned less than this from its rest pose (relative to its parent) is left as it is."""
ROLL_FULL_DEG = 140.0
"""From this turn on, a foot gets the whole roll that brings it closest to its rest pose."""


def _rotation_angle(r):
    """(F,) angle of each rotation (F, 3, 3), radians."""
    return np.arccos(np.clip((np.trace(r, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0))


def foot_axis(skel, foot, rest=None):
    """(3,) unit direction of the foot's bone in the rest pose: from the foot joint to its
    farthest child joint (the toes, whose position the markers fix), else to its farthest end
    site; None for a foot with nothing below it."""
    rest = skel.rest_positions() if rest is None else rest
    kids = [rest[k] - rest[foot] for k in skel.children(foot)]
    pts = kids or list(skel.joints[foot].end_sites)
    far = max(pts, key=np.linalg.norm) if pts else np.zeros(3)
    n = np.linalg.norm(far)
    return far / n if n > 1e-6 else None


def rollable_feet(plan):
    """Joint indices of a humanoid plan's feet that can turn freely (three hinges, as the
    paper's humanoid's): a foot with the file's two DoFs (CMU's rx, rz) could not hold the
    rolled-back rotation, so it keeps the file's."""
    return [b.joint for b in plan if b.role == "foot" and len(b.hinge_names) >= 3]


def foot_rolls(clip, feet):
    """{foot joint: (F, 3, 3) rotation to apply after its local rotation} for each foot of
    `feet` (joint indices) that is turned over somewhere in `clip`; {} for a clean clip.

    Per frame the roll angle phi about the foot's axis a maximises trace(L R(a, phi)), i.e.
    minimises the turn of the rolled local rotation L R(a, phi) from the rest pose:
    phi = atan2(trace(L [a]x), trace(L) - a.L.a), with trace(L [a]x) = a . (L12 - L21,
    L20 - L02, L01 - L10). It is applied in full where the foot is turned ROLL_FULL_DEG or
    more and scaled down to nothing at ROLL_FROM_DEG. Within that ramp, a phi near +-pi could
    take either sign from one frame to the next (the same rotation at full weight, not at a
    part of it); the frames where the file itself flails (05_06's 30-45) show such jumps."""
    skel = clip.skeleton
    rest = skel.rest_positions()
    out = {}
    for foot in feet:
        axis = foot_axis(skel, foot, rest)
        local = chain_matrix(skel.joints[foot].dof_axes.reshape(-1, 3), clip.motion.angles[:, skel.dof_slices[foot]])
        turn = np.degrees(_rotation_angle(local))
        if axis is None or turn.max() <= ROLL_FROM_DEG:
            continue
        a = np.trace(local, axis1=1, axis2=2) - np.einsum("i,fij,j->f", axis, local, axis)
        skew = np.stack([local[:, 1, 2] - local[:, 2, 1], local[:, 2, 0] - local[:, 0, 2],
                         local[:, 0, 1] - local[:, 1, 0]], axis=1)
        weight = np.clip((turn - ROLL_FROM_DEG) / (ROLL_FULL_DEG - ROLL_FROM_DEG), 0.0, 1.0)
        out[foot] = axis_angle_matrix(axis, weight * np.arctan2(skew @ axis, a))
    return out


LEVEL_FULL_SIN = 0.3
"""The sole is levelled fully where the foot's bone is at least this far (sine of its angle)
from the vertical; a bone pointing straight down has no roll to level, so the roll fades to
nothing as the bone nears it."""


LEVEL_STANCE_BAND_M = 0.03
"""level_rolls: a foot stands where its joint is within this of the lowest it gets."""


def _level_angles(skel, foot, rot, pos, rest):
    """(axis (3,), phi (F,) radians, weight (F,) in [0, 1], standing (F,) bool) of one foot:
    its bone (foot_axis), the roll about it that turns its sole to the floor, how much of it
    level_rolls applies, and the frames it stands in; None for a foot with no bone or no sole to level. The sole's
    normal is the foot's own: the mean, over the frames it stands in (LEVEL_STANCE_BAND_M), of
    the way down square to its bone."""
    axis = foot_axis(skel, foot, rest)
    if axis is None:
        return None
    world_down = np.einsum("fji,j->fi", rot[:, foot], np.array([0.0, 0.0, -1.0]))  # in the foot's frame
    square = world_down - np.outer(world_down @ axis, axis)
    standing = pos[:, foot, 2] <= pos[:, foot, 2].min() + LEVEL_STANCE_BAND_M
    normal = square[standing].sum(axis=0)
    if np.linalg.norm(normal) < 1e-6:
        return None
    normal /= np.linalg.norm(normal)
    phi = np.arctan2(np.cross(normal, square) @ axis, square @ normal)
    return axis, phi, np.clip(np.linalg.norm(square, axis=1) / LEVEL_FULL_SIN, 0.0, 1.0), standing


def level_rolls(clip, feet, rot, pos):
    """{foot joint: (F, 3, 3) roll about its bone} for each foot of `feet` (joint indices)
    that turns its sole to face the floor as squarely as the bone's direction allows, in
    every frame; rot (F, J, 3, 3), pos (F, J, 3): the clip's world transforms (after rolling
    turned-over feet back). The sole's normal is the foot's own (_level_angles), so a file
    whose roll holds still is left almost as it is and only a wandering roll is taken out.

    Mocap solvers lose a foot's roll about its bone (the module's docstring): in CMU 05_06
    the right foot's roll spreads 44 degrees (10th to 90th percentile) over the frames it
    stands in, so the box built in one of them stood on its edge in the others. Levelled,
    the reference's sole meets the floor flat wherever the foot does."""
    skel = clip.skeleton
    rest = skel.rest_positions()
    out = {}
    for foot in feet:
        angles = _level_angles(skel, foot, rot, pos, rest)
        if angles is not None:
            axis, phi, weight, _ = angles
            out[foot] = axis_angle_matrix(axis, weight * phi)
    return out


WANDERING_ROLL_DEG = 40.0
"""wandering_feet: a foot whose sole's roll, over the frames it stands in, spreads more than
this (10th to 90th percentile of _level_angles' phi) is levelled by HumanoidConfig.level_feet
"auto". CMU 05_06's right foot spreads 70 degrees; every other foot of the bench's clips 22
at most (05_06's left 6, 05_13's 18 and 5, 90_05's 22 and 13, 02_01's 4 and 6, the Bandai
walk's 5 and 13, the runs 35_17, 35_21, 38_03 6-19, the synthetic walk 0)."""


def wandering_feet(clip, feet, rot, pos):
    """The feet of `feet` (joint indices) whose roll wanders where they stand
    (WANDERING_ROLL_DEG); rot, pos as level_rolls'. A foot standing in fewer than 10 frames
    has too little to judge and is left as the file has it."""
    skel = clip.skeleton
    rest = skel.rest_positions()
    out = []
    for foot in feet:
        angles = _level_angles(skel, foot, rot, pos, rest)
        if angles is None or angles[3].sum() < 10:
            continue
        _, phi, _, standing = angles
        spread = np.degrees(np.subtract(*np.percentile(phi[standing], [90, 10])))
        if spread > WANDERING_ROLL_DEG:
            out.append(foot)
    return out


def rolled_transforms(clip, feet, level=()):
    """clip.global_transforms() with each turned-over foot of `feet` rolled back
    (foot_rolls), and then each foot of `level` (joint indices, HumanoidConfig.level_feet)
    rolled to face the floor (level_rolls). Only the foot's own rotation changes: the roll
    is about its bone, so the toe joint stays where it is, and the joints below keep the
    world rotations the file gives them (the toes' direction is seen by the markers; their
    bend relative to the foot is what was turned over with it). Returns (rot (F, J, 3, 3),
    pos (F, J, 3), {foot: roll} of the turned-over feet)."""
    rot, pos = clip.global_transforms()
    rolls = foot_rolls(clip, feet)
    for foot, roll in rolls.items():
        rot[:, foot] = rot[:, foot] @ roll
    for foot, roll in level_rolls(clip, level, rot, pos).items():
        rot[:, foot] = rot[:, foot] @ roll
    return rot, pos, rolls


def plan_transforms(clip, plan):
    """rolled_transforms with the feet a humanoid plan repairs: its rollable feet rolled back
    where the file turns them over, and those it levels (BodyPlan.level_sole) levelled. What
    the humanoid is built from and its reference tracks, so both see the same feet."""
    rollable = rollable_feet(plan)
    return rolled_transforms(clip, rollable, [b.joint for b in plan if b.level_sole and b.joint in rollable])
