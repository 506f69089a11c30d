"""Which joints of a mocap skeleton become bodies of the humanoid, and what each one is.

The rule, for any naming scheme:
- the pelvis is the first joint below the root that branches (joints above it, such as a
  static `joint_Root`, fold into the free joint);
- two legs are the pelvis's child chains that reach lowest, the spine is the chain that
  reaches highest; the chest is the spine's first branching joint, the neck chain the
  chest's child that reaches highest, the arms its other large children;
- along each chain a joint is a body unless it is rigid in the clip (no DoFs, or angles
  that never move, like cgspeed's LHipJoint) or its whole subtree is tiny (a toe);
- chains end at the foot, the hand and the head: their descendants (toes, fingers, eyes)
  merge into them, and so does every joint off the chains.
Merging only ever drops joints that are rigid or lie below a kept body's subtree, so a
`full` humanoid replays the kept joints of the clip exactly.
"""
from dataclasses import dataclass, field

import numpy as np

from ..errors import NotAHumanoidError


@dataclass
class Chains:
    """The humanoid's parts as lists of candidate joint indices, top to bottom."""

    pelvis: int
    above_pelvis: list
    hub: list
    """Joints between the pelvis and the legs when the legs hang off their own branch."""
    spine: list
    neck: list
    arms: list
    legs: list
    roles: dict = field(default_factory=dict)
    """joint index -> role ('pelvis', 'spine', 'neck', 'head', 'clavicle', 'upperarm', 'forearm', 'hand',
    'hip', 'thigh', 'shin', 'foot')."""


def subtree(skel, i):
    """Indices of joint i and all its descendants (parents come before children in a Skeleton)."""
    out, inside = [i], {i}
    for k in range(i + 1, len(skel.joints)):
        if skel.joints[k].parent in inside:
            out.append(k)
            inside.add(k)
    return out


def _points(skel, rot, pos, joints):
    """World points (n, 3) of the given joints' heads and end sites, for one posed frame."""
    pts = [pos[j] for j in joints]
    pts += [pos[j] + rot[j] @ e for j in joints for e in skel.joints[j].end_sites]
    return np.array(pts)


def rest_extent(skel, i, rest=None):
    """Largest rest distance from joint i's head to any point of its subtree, metres."""
    rest = skel.rest_positions() if rest is None else rest
    pts = _points(skel, np.broadcast_to(np.eye(3), (len(skel.joints), 3, 3)), rest, subtree(skel, i))
    return float(np.linalg.norm(pts - rest[i], axis=1).max())


def static_joints(clip, tol):
    """Indices of joints whose rotation is the identity in every frame (or that have no DoFs)."""
    skel, ang = clip.skeleton, clip.motion.angles
    out = set()
    for i, sl in enumerate(skel.dof_slices):
        if i == 0:
            continue
        moving_t = skel.joints[i].has_translation and np.ptp(clip.motion.translations[:, i], axis=0).max() > 1e-4
        # A joint that never moves is only rigid if it sits on its parent (cgspeed's LHipJoint):
        # in a one-frame T-pose every joint "never moves", and those must stay joints.
        zero_offset = np.linalg.norm(skel.joints[i].offset) < 0.01
        if not moving_t and (sl.stop == sl.start or (zero_offset and np.abs(ang[:, sl]).max() <= tol)):
            out.add(i)
    return out


def _main_chain(skel, start, rest):
    """Joints from `start` down the child with the largest subtree each time."""
    chain, j = [], start
    while True:
        chain.append(j)
        kids = skel.children(j)
        if not kids:
            return chain
        j = max(kids, key=lambda k: rest_extent(skel, k, rest) + np.linalg.norm(skel.joints[k].offset))


def _cut_at_branch(skel, chain):
    """The chain down to its first joint with two or more children (wrist: fingers; head: eyes)."""
    for n, j in enumerate(chain):
        if len(skel.children(j)) >= 2:
            return chain[:n + 1]
    return chain


def _keep(skel, rest, chain, skip, min_segment_m, end):
    """Drop rigid joints, and tiny ones below the chain's end joint `end` (kept unless rigid)."""
    chain = chain[:chain.index(end) + 1]
    out = [c for c in chain if c not in skip and (c == end or rest_extent(skel, c, rest) >= min_segment_m)]
    return out or chain[:1]


def analyse(clip, min_segment_m=0.08, static_tol=1e-4):
    """Find the humanoid's chains in a clip (metres, z up). Raises NotAHumanoidError."""
    from ..mocap.convert import subclip
    skel = clip.skeleton
    rest = skel.rest_positions()
    rot, pos = subclip(clip, [0]).global_transforms()
    rot, pos = rot[0], pos[0]
    everything = _points(skel, rot, pos, range(len(skel.joints)))
    height = float(everything[:, 2].max() - everything[:, 2].min())
    if height < 0.3:
        raise NotAHumanoidError(clip.source, f"the figure is {height:.2f} m tall: too small for a humanoid")

    above, pelvis = [], 0
    while len(skel.children(pelvis)) == 1:
        above.append(pelvis)
        pelvis = skel.children(pelvis)[0]
    kids = skel.children(pelvis)
    name = skel.joints[pelvis].name
    low = {k: _points(skel, rot, pos, subtree(skel, k))[:, 2].min() - pos[pelvis][2] for k in kids}
    high = {k: _points(skel, rot, pos, subtree(skel, k))[:, 2].max() - pos[pelvis][2] for k in kids}
    hub = []
    if len(kids) == 2:
        # Some rigs (MakeHuman) hang both legs off a separate 'Hips' joint beside the spine.
        j = min(kids, key=lambda k: low[k])
        while len(skel.children(j)) == 1:
            hub.append(j)
            j = skel.children(j)[0]
        hub.append(j)
        leg_kids = skel.children(j)
        if len(leg_kids) < 2:
            raise NotAHumanoidError(clip.source, f"no pelvis: joint {name!r} should branch into two legs and a spine")
        for k in leg_kids:
            low[k] = _points(skel, rot, pos, subtree(skel, k))[:, 2].min() - pos[pelvis][2]
        kids = [k for k in kids if k != hub[0]] + leg_kids
    if len(kids) < 3:
        raise NotAHumanoidError(clip.source, f"no pelvis: joint {name!r} should branch into two legs and a spine")
    legs = sorted((k for k in kids if k not in high or len(hub) == 0), key=lambda k: low[k])[:2]
    if any(low[k] > -0.25 * height for k in legs):
        raise NotAHumanoidError(clip.source, f"no two legs reach down from {name!r}: not a humanoid skeleton")
    spine_root = max((k for k in kids if k not in legs and k in high), key=lambda k: high[k])
    if high[spine_root] < 0.15 * height:
        raise NotAHumanoidError(clip.source, f"no spine rises from {name!r}: not a humanoid skeleton")

    skip = static_joints(clip, static_tol)
    # The chest is the first spine joint where two arm-sized branches leave beside a third (the neck).
    spine, j = [], spine_root
    while True:
        kids_j = skel.children(j)
        big = [k for k in kids_j if rest_extent(skel, k, rest) >= 0.25 * height]
        if len(big) >= 2 and len(kids_j) >= 3:
            break
        if not kids_j:
            raise NotAHumanoidError(clip.source, f"no chest with two arms along the spine from {skel.joints[spine_root].name!r}")
        spine.append(j)
        j = max(kids_j, key=lambda k: rest_extent(skel, k, rest))
    chest = j
    spine.append(chest)
    chest_kids = skel.children(chest)
    # Arms are the chest's two longest branches (arms may be raised above the head in frame 0);
    # the neck is the remaining branch that reaches highest.
    arm_roots = sorted(chest_kids, key=lambda k: -rest_extent(skel, k, rest))[:2]
    others = [k for k in chest_kids if k not in arm_roots]
    if not others or any(rest_extent(skel, k, rest) < 0.2 * height for k in arm_roots):
        raise NotAHumanoidError(clip.source, f"no neck and two arms branch from the chest {skel.joints[chest].name!r}: not a humanoid skeleton")
    neck_root = max(others, key=lambda k: _points(skel, rot, pos, subtree(skel, k))[:, 2].max())

    neck = _main_chain(skel, neck_root, rest)
    head_chain = _cut_at_branch(skel, neck)
    head = head_chain[-1] if len(head_chain) < len(neck) else max(
        (c for c in neck if rest_extent(skel, c, rest) >= min_segment_m), key=neck.index, default=neck[0])
    arms = []
    for k in arm_roots:
        chain = _main_chain(skel, k, rest)
        arms.append(_keep(skel, rest, chain, skip, min_segment_m, _cut_at_branch(skel, chain)[-1]))
    leg_chains = []
    for k in legs:
        chain = [c for c in _main_chain(skel, k, rest) if c not in skip]
        # Thigh and shin are the leg's two longest consecutive bones; the foot comes next.
        bones = [np.linalg.norm(rest[b] - rest[a]) for a, b in zip(chain[:-1], chain[1:])]
        if len(bones) < 2:
            raise NotAHumanoidError(clip.source, f"the leg from {skel.joints[k].name!r} has no knee and ankle")
        knee = int(np.argmax([a + b for a, b in zip(bones[:-1], bones[1:])])) + 1
        leg_chains.append(_keep(skel, rest, chain, skip, min_segment_m, chain[knee + 1]))
    chains = Chains(pelvis=pelvis, above_pelvis=above, hub=[c for c in hub if c not in skip],
                    spine=[c for c in spine if c not in skip] or [chest],
                    neck=_keep(skel, rest, neck, skip, min_segment_m, head), arms=arms, legs=leg_chains)
    _assign_roles(chains)
    return chains


def _assign_roles(chains):
    """Roles from the chain ends up: hand <- forearm <- upper arm <- clavicle(s); foot <- shin <- thigh <- hip."""
    roles = {chains.pelvis: "pelvis"}
    roles.update({j: "pelvis" for j in chains.hub})
    roles.update({j: "spine" for j in chains.spine})
    roles.update({j: "neck" for j in chains.neck[:-1]})
    roles[chains.neck[-1]] = "head"
    for chain in chains.arms:
        _limb_roles(chain, ("clavicle", "upperarm", "forearm", "hand"), roles)
    for chain in chains.legs:
        _limb_roles(chain, ("hip", "thigh", "shin", "foot"), roles)
    chains.roles = roles


def _limb_roles(chain, names, roles):
    girdle, upper, lower, end = names
    for k, j in enumerate(reversed(chain)):
        roles[j] = (end, lower, upper)[k] if k < 3 else girdle
