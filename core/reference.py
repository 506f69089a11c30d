"""Reference trajectories: what the imitation policy tracks, from a clip and its humanoid.

At the policy rate (30 Hz by default), per frame:
  qpos (F, nq)   free root (position, quaternion w x y z) + hinge angles, radians, unwrapped
  qvel (F, nv)   finite differences on the manifold (mj_differentiatePos), central
  body_pos (F, B, 3), body_quat (F, B, 4)   world pose of each humanoid body (plan order)
  ee_pos (F, E, 3)   feet, hands and head
  com (F, 3)     centre of mass
and the lowest root height of the clip (the fall threshold is measured from it). The clip is
moved up or down so that its standing feet are on the floor (floor_shift).
"""
from dataclasses import dataclass, fields

import mujoco
import numpy as np

from .rotations import decompose_xyz, matrix_to_quat, twist_angle

POLICY_FPS = 30.0


@dataclass
class Reference:
    fps: float
    qpos: np.ndarray
    qvel: np.ndarray
    body_pos: np.ndarray
    body_quat: np.ndarray
    ee_pos: np.ndarray
    com: np.ndarray
    lowest_root_z: float
    z_shift_m: float
    """Metres added to the clip's heights so that its standing feet are on the floor (floor_shift)."""
    body_names: list
    ee_names: list

    @property
    def frames(self):
        return self.qpos.shape[0]

    def save(self, path):
        """Write as .npz (plain arrays and strings; loads without pickle)."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self)}
        arrays["body_names"] = np.array(self.body_names, dtype=str)
        arrays["ee_names"] = np.array(self.ee_names, dtype=str)
        np.savez(path, **arrays)

    @classmethod
    def load(cls, path):
        with np.load(path, allow_pickle=False) as z:
            kw = {f.name: z[f.name] for f in fields(cls)}
        for k in ("fps", "lowest_root_z", "z_shift_m"):
            kw[k] = float(kw[k])
        kw["body_names"] = [str(s) for s in kw["body_names"]]
        kw["ee_names"] = [str(s) for s in kw["ee_names"]]
        return cls(**kw)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _continuous(sols):
    """Pick per frame the solution closest to the previous pick: sols (S, F, k) -> (F, k).

    The distances between every pair of solutions of consecutive frames are computed at
    once; only the chain of choices is a Python loop (over plain ints).
    """
    n_sol, frames = sols.shape[:2]
    if n_sol == 1:
        return sols[0].copy()
    dist = np.abs(_wrap(sols[:, None, 1:] - sols[None, :, :-1])).sum(axis=-1)  # (S now, S before, F-1)
    # best[t][c]: the closest solution at frame t+1 to solution c at frame t (the first of
    # equals, as min() picks); the chain is then a table lookup per frame (a 10-minute clip
    # took 15 s when each frame compared its solutions in Python)
    best = np.moveaxis(dist.argmin(axis=0), 1, 0).tolist()  # (F-1, S before)
    pick, choice = [0], 0
    for row in best:
        choice = row[choice]
        pick.append(choice)
    return sols[np.array(pick), np.arange(frames)]


def hinge_angles(rel, axes, hint=None):
    """Angles q (F, k) with rel ~= R(a1, q1) ... R(ak, qk); rel (F, 3, 3), axes (k, 3) orthonormal.

    Exact when `rel` is reachable by the hinges. With fewer than three hinges the missing
    rotation is dropped (the axes are completed to a frame and the extra angle ignored).
    Successive frames are kept continuous (no Euler-branch flips, no 2 pi wraps); `hint`
    (F, k), the file's own angles, picks the branch of the first frame.
    """
    k = len(axes)
    if k == 0:
        return np.zeros((rel.shape[0], 0))
    if k == 1:
        sols = twist_angle(rel, axes[0])[None, :, None]
    else:
        a = [np.asarray(x, float) for x in axes]
        if k == 2:
            a.append(np.cross(a[0], a[1]))
        basis = np.stack(a, axis=1)
        flip = np.linalg.det(basis) < 0
        if flip:  # a left-handed axis order (ASF's z, y, x): turn the last axis, negate its angle
            basis[:, 2] *= -1
        m = np.einsum("ji,fjk,kl->fil", basis, rel, basis)
        q = decompose_xyz(m)
        if flip:
            q[:, 2] *= -1
        alt = np.stack([q[:, 0] + np.pi, np.pi - q[:, 1], q[:, 2] + np.pi], axis=1)
        if flip:
            alt[:, 2] = q[:, 2] - np.pi
        sols = np.stack([q, alt])
        if k == 2:
            # Of the two Euler solutions, the one whose completing third angle is ~0 is exact.
            best = np.argmin(np.abs(_wrap(sols[:, :, 2])), axis=0)
            sols = sols[best, np.arange(sols.shape[1]), :2][None]
    # Continuity beats the file: mocap files themselves flip between the two Euler solutions
    # (CMU 05_06 rfemur jumps by pi in all three angles), which would be a velocity spike.
    start = sols[:, 0] if hint is None else hint[0] + _wrap(sols[:, 0] - hint[0])
    first = int(np.argmin(np.abs(_wrap(start - (0 if hint is None else hint[0]))).sum(axis=1)))
    sols = sols.copy()
    sols[:, 0] = start[first]
    angles = np.unwrap(_continuous(sols), axis=0)
    # Whole turns are free: centre each hinge's trajectory on [-pi, pi] so it meets the joint range.
    return angles - 2 * np.pi * np.round(angles.mean(axis=0) / (2 * np.pi))


def root_quaternions(rot):
    """World rotations (F, 3, 3) -> quaternions (F, 4) without sign flips between frames."""
    q = matrix_to_quat(rot)
    flips = np.sign(np.sum(q[1:] * q[:-1], axis=1))
    flips[flips == 0] = 1
    return q * np.concatenate([[1.0], np.cumprod(flips)])[:, None]


def _depth(skel, j):
    d = 0
    while skel.joints[j].parent >= 0:
        j, d = skel.joints[j].parent, d + 1
    return d


def _ancestors(skel, j):
    out = {j}
    while skel.joints[j].parent >= 0:
        j = skel.joints[j].parent
        out.add(j)
    return out


def orientation_anchors(skel, plan):
    """Per body, the clip joint whose world orientation its hinges reproduce, and its moving ancestor.

    A body with hinges carries rigid (hinge-less) child bodies and merged joints with it. When
    kept bodies hang below that rigid group (the paper's spine: upperback with a rigid thorax
    carrying the neck and arms), the hinges match the orientation of the group's deepest joint
    above them (the thorax), so the limbs attach with the right orientation. Otherwise (and
    always for the `full` humanoid, whose merged joints are rigid or leaves) it is the body's
    own joint.
    Returns (anchor joint per body, plan index of the nearest ancestor body with hinges or the pelvis).
    """
    def moving(i):
        return plan[i].parent < 0 or len(plan[i].hinge_names) > 0

    mover = []
    for i, body in enumerate(plan):
        m = body.parent
        while m >= 0 and not moving(m):
            m = plan[m].parent
        mover.append(max(m, 0))
    anchor = []
    for i, body in enumerate(plan):
        group = set(body.members)
        for k, other in enumerate(plan):
            if k != i and not moving(k) and mover[k] == i:
                group |= set(other.members)
        below = [plan[k].joint for k in range(len(plan)) if k != i and moving(k) and mover[k] == i and plan[k].parent >= 0]
        if not below or body.parent < 0:
            anchor.append(body.joint)
            continue
        common = set.intersection(*(_ancestors(skel, j) for j in below)) & group
        anchor.append(max(common, key=lambda j: _depth(skel, j)) if common else body.joint)
    return anchor, mover


def clip_qpos(clip, humanoid):
    """(F, nq) qpos of the humanoid following the clip at the clip's own frame rate (no lift).
    Feet the file turns over are rolled back first, and levelled where the humanoid's plan
    says (core.mocap.foot_roll)."""
    from .mocap.foot_roll import plan_transforms

    rot, pos, _ = plan_transforms(clip, humanoid.plan)
    model = humanoid.model
    qpos = np.zeros((clip.frames, model.nq))
    pelvis = humanoid.plan[0].joint
    qpos[:, 0:3] = pos[:, pelvis]
    qpos[:, 3:7] = root_quaternions(rot[:, pelvis])
    skel = clip.skeleton
    anchor, mover = orientation_anchors(skel, humanoid.plan)
    for b, (body, adr) in enumerate(zip(humanoid.plan, humanoid.hinge_qpos)):
        if body.parent < 0 or len(adr) == 0:
            continue
        parent = anchor[mover[b]]
        rel = np.einsum("fji,fjk->fik", rot[:, parent], rot[:, anchor[b]])
        own = skel.joints[body.joint]
        same = own.dof_axes.shape == body.hinge_axes.shape and np.allclose(own.dof_axes, body.hinge_axes)
        hint = clip.motion.angles[:, skel.dof_slices[body.joint]] if same else None
        qpos[:, adr] = hinge_angles(rel, body.hinge_axes, hint)
    return qpos


def box_bottom_z(centre_z, z_row, half):
    """World z of a box's lowest corner: centre heights centre_z (...), the third rows of its
    world rotations z_row (..., 3) (the world z of its local axes) and half-sizes half (..., 3)."""
    return centre_z - np.sum(np.abs(z_row) * half, axis=-1)


def lowest_geom_z(model, data, geoms=None):
    """Lowest world z of any body collision shape (capsules, spheres, boxes) after kinematics;
    geoms: only these geom ids."""
    g = np.flatnonzero(model.geom_bodyid != 0) if geoms is None else np.asarray(geoms, dtype=int)
    size, centre = model.geom_size[g], data.geom_xpos[g]
    zrow = data.geom_xmat[g][:, 6:9]  # third row of each rotation: world z of the local axes
    kind = model.geom_type[g]
    box = box_bottom_z(centre[:, 2], zrow, size)
    capsule = centre[:, 2] - np.abs(zrow[:, 2]) * size[:, 1] - size[:, 0]
    sphere = centre[:, 2] - size[:, 0]
    low = np.where(kind == mujoco.mjtGeom.mjGEOM_BOX, box,
                   np.where(kind == mujoco.mjtGeom.mjGEOM_CAPSULE, capsule, sphere))
    return float(low.min()) if low.size else 0.0


STANCE_SPEED_M_S = 0.25
"""A foot whose joint moves slower than this on the floor plane is standing (for the floor)."""


def floor_shift(model, data, qpos, feet, fps):
    """Metres to add to a clip's heights so that it stands on the floor: minus the median of
    the lowest point of a standing foot's shapes (frames where that foot's joint moves slower
    than STANCE_SPEED_M_S horizontally). From the first frame alone, a clip that starts on a
    toe or a heel floats or sinks for the rest of it: CMU 02_01 floated 47 mm above the floor
    (its feet touched it in 0-2 % of frames) and 05_06 sank 70 mm (median) into it, errors
    that the simulation, standing on the floor, adds to every frame's MPJPE. Without feet, or
    when no foot ever stands, the lowest shape of the first frame touches the floor.
    qpos (F, nq); feet: body ids."""
    geoms = [np.flatnonzero(model.geom_bodyid == b) for b in feet]
    if not feet or any(g.size == 0 for g in geoms) or qpos.shape[0] < 2:
        data.qpos[:] = qpos[0]
        mujoco.mj_kinematics(model, data)
        return -lowest_geom_z(model, data)
    low, xy = np.empty((qpos.shape[0], len(feet))), np.empty((qpos.shape[0], len(feet), 2))
    for t in range(qpos.shape[0]):
        data.qpos[:] = qpos[t]
        mujoco.mj_kinematics(model, data)
        low[t] = [lowest_geom_z(model, data, g) for g in geoms]
        xy[t] = data.xpos[feet, :2]
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=2) * fps
    speed = np.minimum(np.vstack([speed[:1], speed]), np.vstack([speed, speed[-1:]]))  # (F, K): either side
    standing = speed < STANCE_SPEED_M_S
    if not standing.any():
        data.qpos[:] = qpos[0]
        mujoco.mj_kinematics(model, data)
        return -lowest_geom_z(model, data)
    return -float(np.median(low[standing]))


def make_reference(clip, humanoid, fps=POLICY_FPS):
    """The humanoid's reference trajectory for a clip (metres, z up) at `fps`."""
    if clip.frames < 2:
        raise ValueError(f"{clip.source}: {clip.frames} frame(s) is too short for a reference trajectory")
    sampled = clip.resample(fps) if abs(clip.fps - fps) > 1e-9 else clip
    qpos = clip_qpos(sampled, humanoid)
    model = humanoid.model
    data = mujoco.MjData(model)
    shift = floor_shift(model, data, qpos, [humanoid.body_ids[k] for k, p in enumerate(humanoid.plan)
                                           if p.role == "foot"], fps)
    qpos[:, 2] += shift

    ids = humanoid.body_ids
    f = sampled.frames
    body_pos, body_quat, com = np.empty((f, len(ids), 3)), np.empty((f, len(ids), 4)), np.empty((f, 3))
    root_id = ids[0]
    for t in range(f):
        data.qpos[:] = qpos[t]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        body_pos[t] = data.xpos[ids]
        body_quat[t] = data.xquat[ids]
        com[t] = data.subtree_com[root_id]
    qvel = finite_velocities(model, qpos, 1.0 / fps)
    ee = humanoid.end_effectors
    return Reference(fps=float(fps), qpos=qpos, qvel=qvel, body_pos=body_pos, body_quat=body_quat,
                     ee_pos=body_pos[:, ee], com=com, lowest_root_z=float(qpos[:, 2].min()), z_shift_m=float(shift),
                     body_names=[p.name for p in humanoid.plan], ee_names=[humanoid.plan[i].name for i in ee])


def finite_velocities(model, qpos, dt):
    """(F, nv) central differences of qpos on the manifold; one-sided at both ends."""
    f = qpos.shape[0]
    qvel = np.zeros((f, model.nv))
    for t in range(f):
        a, b = max(t - 1, 0), min(t + 1, f - 1)
        mujoco.mj_differentiatePos(model, qvel[t], dt * (b - a), qpos[a], qpos[b])
    return qvel
