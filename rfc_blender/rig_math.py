"""Armature <-> core skeleton math: plain numpy, no bpy, unit-testable.

Conventions. `core` gives every joint the world frame as its rest orientation; a Blender
bone has its own rest matrix B_j = [R_j | h_j] (armature space: rotation from head, tail
and roll, and the head). Blender poses a bone with
    M_j = M_parent @ (B_parent^-1 @ B_j) @ L_j,       M_root = B_root @ L_root,
where L_j is the bone's basis (location, quaternion rotation). Asking the posed bone to be
the core joint's world transform applied to the rest bone, M_j = [G_j R_j | p_j], gives
    rotation  R_j^T @ local_j @ R_j            (local_j = G_parent^T G_j, core's local rotation)
    location  R_j^T @ (t_j - (h_j - h_parent))  (t_j = core's local translation, h_parent = 0 for a root)
which `pose_basis` computes and `clip_from_pose` inverts. The armature object sits at the
world origin with identity transform on import; export takes any object transform.
Lengths are metres = Blender units (scene unit scale 1).
"""
import numpy as np

from .engine import mocap, rotations

MIN_BONE_LENGTH = 1e-3
"""Metres; a child or end site closer than this does not give a bone its direction."""

DEFAULT_BONE_FRACTION = 0.05
"""Length of a bone that has nothing to point at, as a fraction of the skeleton's rest extent."""

TRANSLATION_TOL = 1e-5
"""Metres; on export a joint whose local translation moves more than this gets translation DoFs."""

EXPORT_DOF_NAMES = ("rx", "ry", "rz")
"""Every exported joint has three hinges about x, y, z (intrinsic XYZ Euler angles)."""


def bone_layout(skeleton):
    """Rest heads and tails of one bone per joint, metres, world (= armature) axes.

    The tail points at the first child whose head is not at this joint, else the first end
    site, else (zero-length bones) a default length along the parent bone's direction
    (+z for a root). Returns heads (J, 3), tails (J, 3).
    """
    heads = skeleton.rest_positions()
    joints = skeleton.joints
    extent = float(np.ptp(heads, axis=0).max()) if len(joints) > 1 else 0.0
    for j in joints:
        for e in j.end_sites:
            extent = max(extent, float(np.linalg.norm(e)))
    default_len = max(DEFAULT_BONE_FRACTION * extent, 10 * MIN_BONE_LENGTH)
    tails = np.empty_like(heads)
    children = [[] for _ in joints]
    for i, j in enumerate(joints):
        if j.parent >= 0:
            children[j.parent].append(i)
    for i, j in enumerate(joints):
        candidates = [np.asarray(joints[c].offset, float) for c in children[i]]
        candidates += [np.asarray(e, float) for e in j.end_sites]
        vec = next((v for v in candidates if np.linalg.norm(v) >= MIN_BONE_LENGTH), None)
        if vec is None:
            if j.parent >= 0:
                d = tails[j.parent] - heads[j.parent]
                d = d / np.linalg.norm(d)
            else:
                d = np.array([0.0, 0.0, 1.0])
            vec = default_len * d
        tails[i] = heads[i] + vec
    return heads, tails


def continuous_quats(q):
    """Flip signs of unit quaternions (F, ..., 4) so consecutive frames have a positive dot.

    q and -q are the same rotation; F-Curves interpolate components, so neighbours must agree.
    """
    q = np.array(q, dtype=float)
    if len(q) < 2:
        return q
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.cumsum(dots < 0, axis=0) % 2
    q[1:] *= np.where(flips[..., None] == 1, -1.0, 1.0)
    return q


def pose_basis(clip, rest_rot, rest_heads):
    """Pose-bone basis per frame that reproduces `clip` on bones with the given rest matrices.

    rest_rot (J, 3, 3): bone rest rotations (armature space, `bone.matrix_local`);
    rest_heads (J, 3): bone rest heads. Returns quaternions (F, J, 4) (w, x, y, z), continuous
    in time, and locations (F, J, 3) (zero for joints without translation).
    """
    rest_rot = np.asarray(rest_rot, dtype=float)
    rest_heads = np.asarray(rest_heads, dtype=float)
    local = clip.local_rotations()
    bone_local = np.swapaxes(rest_rot, -1, -2) @ local @ rest_rot
    quats = continuous_quats(rotations.matrix_to_quat(bone_local))
    parents = np.array([j.parent for j in clip.skeleton.joints])
    parent_heads = np.where((parents >= 0)[:, None], rest_heads[np.maximum(parents, 0)], 0.0)
    rest_offset = rest_heads - parent_heads
    locs = ((clip.motion.translations - rest_offset)[..., None, :] @ rest_rot)[..., 0, :]
    moving = np.array([j.has_translation for j in clip.skeleton.joints])
    locs[:, ~moving] = 0.0
    return quats, locs


def polar_rotation(m):
    """Nearest rotation matrices to (..., 3, 3) (drops scale and shear; polar decomposition)."""
    m = np.asarray(m, dtype=float)
    flat = m.reshape(-1, 3, 3)
    u, _, vt = np.linalg.svd(flat)
    neg = np.linalg.det(u @ vt) < 0
    u[neg, :, -1] *= -1.0
    return (u @ vt).reshape(m.shape)


def world_scale(matrix_world):
    """Uniform scale of a 4x4 object matrix; raises ValueError for a non-uniform one."""
    s = np.linalg.norm(np.asarray(matrix_world, dtype=float)[:3, :3], axis=0)
    if np.ptp(s) > 1e-4 * s.max():
        raise ValueError(f"the armature object has a non-uniform scale {tuple(np.round(s, 4))}: apply it first")
    return float(s.mean())


def clip_from_pose(names, parents, rest_mats, posed_mats, fps, matrix_world=None, tails=None, source=""):
    """A core Clip from an armature's rest pose and its evaluated pose per frame.

    names (J,), parents (J,) (index, -1 for a root; parents before children);
    rest_mats (J, 4, 4) bone rest matrices and posed_mats (F, J, 4, 4) pose-bone matrices,
    both in armature space; matrix_world (4, 4) of the armature object (default identity);
    tails (J, 3) rest tails, which become end sites of bones without children.
    Every joint gets three hinges about x, y, z (angles of R_x R_y R_z, unwrapped in time);
    a root, and any joint whose local translation moves, gets translation too.
    """
    rest_mats = np.asarray(rest_mats, dtype=float)
    posed_mats = np.asarray(posed_mats, dtype=float)
    w = np.eye(4) if matrix_world is None else np.asarray(matrix_world, dtype=float)
    scale = world_scale(w)
    w_rot = polar_rotation(w[:3, :3])
    to_world = lambda p: p @ w[:3, :3].T + w[:3, 3]
    parents = np.asarray(parents, dtype=int)
    n, frames = len(names), posed_mats.shape[0]
    rest_heads = to_world(rest_mats[:, :3, 3])
    rest_world = w_rot @ polar_rotation(rest_mats[:, :3, :3])
    posed_world = w_rot @ polar_rotation(posed_mats[:, :, :3, :3])
    heads = to_world(posed_mats[:, :, :3, 3])
    glob = posed_world @ np.swapaxes(rest_world, -1, -2)
    is_root = parents < 0
    pidx = np.maximum(parents, 0)
    g_par = np.where(is_root[None, :, None, None], np.eye(3), glob[:, pidx])
    local = np.swapaxes(g_par, -1, -2) @ glob
    offsets = np.where(is_root[:, None], rest_heads, rest_heads - rest_heads[pidx])
    rel = np.where(is_root[None, :, None], heads, heads - heads[:, pidx])
    trans = np.einsum("fjba,fjb->fja", g_par, rel)
    moving = is_root | (np.abs(trans - offsets).max(axis=(0, 2)) > TRANSLATION_TOL * max(scale, 1e-9))
    trans = np.where(moving[None, :, None], trans, offsets[None])
    angles = np.unwrap(rotations.decompose_xyz(local), axis=0)
    has_children = np.zeros(n, bool)
    has_children[pidx[~is_root]] = True
    joints = []
    for i in range(n):
        ends = []
        if tails is not None and not has_children[i]:
            ends = [to_world(np.asarray(tails[i], dtype=float)) - rest_heads[i]]
        joints.append(mocap.Joint(
            name=names[i], parent=int(parents[i]), offset=offsets[i], dof_axes=np.eye(3),
            dof_names=EXPORT_DOF_NAMES, end_sites=ends, has_translation=bool(moving[i])))
    motion = mocap.Motion(angles=angles.reshape(frames, 3 * n), translations=trans)
    return mocap.Clip(mocap.Skeleton(joints), motion, float(fps), source, up_axis="z", units="m", scale=1.0)


def blender_fps(fps):
    """(render.fps, render.fps_base) with fps / fps_base == fps as closely as Blender allows.

    Whole rates stay whole (120 -> (120, 1.0)); NTSC rates use Blender's 1.001 base
    (23.976 -> (24, 1.001), 29.97 -> (30, 1.001)); anything else rounds up to a whole
    number with a matching base (33.33 -> (34, 1.02)).
    """
    fps = float(fps)
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    whole = round(fps)
    if whole >= 1 and abs(fps - whole) < 1e-3:
        return int(whole), 1.0
    ntsc = round(fps * 1.001)
    if abs(ntsc / 1.001 - fps) < 1e-3:
        return int(ntsc), 1.001
    up = int(np.ceil(fps))
    return up, up / fps
