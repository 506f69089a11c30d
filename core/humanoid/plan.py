"""The body plan: kept joints -> bodies with hinges, positions, merged members and roles.

Presets only change which joints are kept and how many hinges each gets; everything
else (placement, merging, geometry, gains) follows from the skeleton.
"""
from dataclasses import dataclass, field

import numpy as np

from .topology import analyse, subtree

# The paper's humanoid from CMU subject 08 (DESIGN.md): 38 DoFs = 6 root + 32 hinges.
# joint -> number of hinges: None = the ASF's own dofs, 3 = three axes of its frame, 0 = rigid body.
CMU_PAPER = {
    "root": None,
    "lfemur": None, "ltibia": None, "lfoot": 3, "rfemur": None, "rtibia": None, "rfoot": 3,
    "lowerback": 0, "upperback": None, "thorax": 0, "lowerneck": None, "head": 0,
    "lclavicle": None, "lhumerus": None, "lradius": None, "lwrist": 0,
    "rclavicle": None, "rhumerus": None, "rradius": None, "rwrist": 0,
}
CMU_ROLES = {
    "root": "pelvis", "lowerback": "spine", "upperback": "spine", "thorax": "spine", "lowerneck": "neck",
    "head": "head", "lfemur": "thigh", "ltibia": "shin", "lfoot": "foot", "lclavicle": "clavicle",
    "lhumerus": "upperarm", "lradius": "forearm", "lwrist": "hand",
}
CMU_ROLES.update({"r" + k[1:]: v for k, v in CMU_ROLES.items() if k.startswith("l") and k != "lowerback" and k != "lowerneck"})


@dataclass
class BodyPlan:
    """One MuJoCo body."""

    name: str
    joint: int
    """Source joint index (the body's frame is that joint's head, world-aligned at rest)."""
    parent: int
    """Index of the parent body in the plan, -1 for the pelvis (free joint)."""
    pos: np.ndarray
    """(3,) rest position in the parent body's frame, metres."""
    role: str
    hinge_axes: np.ndarray
    """(k, 3) hinge axes in composition order (R = R(a1, q1) R(a2, q2) ...)."""
    hinge_names: list
    hinge_limits: np.ndarray = None
    """(k, 2) radians, or None."""
    members: list = field(default_factory=list)
    """Source joints whose geometry this body carries (its own joint first)."""
    level_sole: bool = False
    """A foot whose sole the reference keeps facing the floor (HumanoidConfig.level_feet)."""


def _complete_frame(axes):
    """Three orthonormal axes starting with the given one or two (a1, a2, a1 x a2)."""
    axes = [np.asarray(a, float) for a in axes]
    if len(axes) == 1:
        helper = np.eye(3)[np.argmin(np.abs(axes[0]))]
        axes.append(np.cross(axes[0], helper) / np.linalg.norm(np.cross(axes[0], helper)))
    if len(axes) == 2:
        c = np.cross(axes[0], axes[1])
        axes.append(c / np.linalg.norm(c))
    return np.array(axes[:3])


def is_cmu(skeleton):
    """True for Acclaim/CMU skeletons with the bone set the paper's preset needs."""
    return set(CMU_PAPER) <= set(skeleton.names)


def _clip_limits(clip, j, margin):
    """BVH joints have no limits: the clip's own range widened by `margin` (radians).

    The channels are unwrapped and centred by whole turns as core.reference.clip_qpos does
    for the hinges. Raw and cut at +-pi, a channel past pi (Bandai's UpperLeg_L_Zrotation,
    2.9 to 3.5 rad) got a range on the other turn from its hinge angle (-3.1), and the range
    widened to hold both was the whole circle: no limit on one hip, while the other had one."""
    ang = np.unwrap(clip.motion.angles[:, clip.skeleton.dof_slices[j]], axis=0)
    ang = ang - 2 * np.pi * np.round(ang.mean(axis=0) / (2 * np.pi))
    return np.stack([ang.min(axis=0) - margin, ang.max(axis=0) + margin], axis=1)


def make_plan(clip, config):
    """List of BodyPlan, parents first; the first body is the pelvis (free joint)."""
    skel = clip.skeleton
    preset = config.preset
    if preset == "auto":
        preset = "cmu" if is_cmu(skel) else "full"
    if preset == "cmu":
        if not is_cmu(skel):
            missing = sorted(set(CMU_PAPER) - set(skel.names))
            raise ValueError(f"preset 'cmu' needs a CMU/Acclaim skeleton; missing bones {missing[:5]}")
        kept = {skel.index[n]: k for n, k in CMU_PAPER.items()}
        roles = {skel.index[n]: r for n, r in CMU_ROLES.items()}
        pelvis = skel.index["root"]
    elif preset == "full":
        chains = analyse(clip, config.min_segment_m, config.static_angle_rad)
        roles = chains.roles
        kept = {j: None for j in roles}
        pelvis = chains.pelvis
    else:
        raise ValueError(f"unknown humanoid preset {preset!r}: expected 'auto', 'cmu' or 'full'")
    rest = skel.rest_positions()
    order = [j for j in range(len(skel.joints)) if j in kept and j in subtree(skel, pelvis)]
    body_of = {}
    plans = []
    for j in order:
        joint = skel.joints[j]
        parent_j = joint.parent
        while parent_j >= 0 and parent_j not in body_of and j != pelvis:
            parent_j = skel.joints[parent_j].parent
        parent = body_of.get(parent_j, -1) if j != pelvis else -1
        n = kept[j]
        if j == pelvis or n == 0:
            axes, names, limits = np.zeros((0, 3)), [], None
        elif n is None:
            axes, names = joint.dof_axes, [f"{joint.name}_{d}" for d in joint.dof_names]
            limits = joint.limits if joint.limits is not None else _clip_limits(clip, j, np.deg2rad(config.limit_margin_deg))
        else:
            axes = _complete_frame(joint.dof_axes[:2]) if len(joint.dof_axes) else np.eye(3)
            names = [f"{joint.name}_h{k}" for k in range(n)]
            limits = np.tile([-np.pi / 2, np.pi / 2], (n, 1))
            axes = axes[:n]
        pos = rest[j] - (rest[plans[parent].joint] if parent >= 0 else 0.0)
        body_of[j] = len(plans)
        plans.append(BodyPlan(name=joint.name, joint=j, parent=parent, pos=np.asarray(pos, float),
                              role=roles.get(j, "spine"), hinge_axes=np.asarray(axes).reshape(-1, 3),
                              hinge_names=names, hinge_limits=limits, members=[j],
                              level_sole=config.level_feet is True and roles.get(j) == "foot"))
    for j in range(len(skel.joints)):
        if j in body_of or j not in subtree(skel, pelvis):
            continue
        a = skel.joints[j].parent
        while a not in body_of:
            a = skel.joints[a].parent
        plans[body_of[a]].members.append(j)
    if config.level_feet == "auto":
        _level_wandering_feet(clip, plans)
    return plans, preset


def _level_wandering_feet(clip, plans):
    """HumanoidConfig.level_feet "auto": level the feet whose roll wanders where they stand
    (core.mocap.foot_roll.wandering_feet), judged on the transforms the reference would have
    without levelling (turned-over feet rolled back)."""
    from ..mocap.foot_roll import rollable_feet, rolled_transforms, wandering_feet

    feet = rollable_feet(plans)
    rot, pos, _ = rolled_transforms(clip, feet)
    levelled = set(wandering_feet(clip, feet, rot, pos))
    for plan in plans:
        plan.level_sole = plan.joint in levelled
