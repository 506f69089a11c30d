"""Simulated body poses (world) -> pose-bone keys, and forces -> arrow keys: numpy, no bpy.

A humanoid body stands for one clip joint = one bone of the same name, and its frame is
that joint's head, world-aligned at rest (core's convention), so a body's world pose
(R = body_quat, p = body_pos) moves its bone rigidly from the rest pose:
    T_j = [R | p - R h_j]     (world, h_j = the bone's rest head in world space)
and M_j = T_j @ W @ B_j is the bone's posed world matrix (W the armature object's matrix,
B_j the rest matrix `bone.matrix_local`). Bones merged into a body (fingers, toes, a neck
folded into the head) share their body's T; bones above the pelvis keep T = I (static).
In armature space T'_j = W^-1 T_j W (rigid even when W scales uniformly), and Blender's
pose evaluation M_j = M_parent @ B_parent^-1 @ B_j @ L_j gives the pose-bone basis
    L_j = B_j^-1 @ T'_parent^-1 @ T'_j @ B_j          (T'_parent = I for a root bone),
so a merged bone gets L = I and a body bone the rotation (and location) that puts it
exactly where the simulation had its body.
"""
import numpy as np

from .engine import rotations
from .rig_math import continuous_quats

ARROW_MIN_N = 1e-3
"""A force below this many newtons hides its arrow (scale 0)."""


def body_of_bones(names, parents, body_names):
    """Per bone, the index into body_names of the body that moves it (its own or the nearest
    ancestor's), or -1 for bones above the pelvis (static)."""
    index = {n: i for i, n in enumerate(body_names)}
    out = np.full(len(names), -1, dtype=int)
    for j, name in enumerate(names):  # parents come before children
        if name in index:
            out[j] = index[name]
        elif parents[j] >= 0:
            out[j] = out[parents[j]]
    return out


def pose_keys(names, parents, rest_mats, body_names, body_pos, body_quat, matrix_world=None):
    """Pose-bone (quaternions (F, J, 4) wxyz, locations (F, J, 3)) reproducing the result.

    names/parents: bones, parents first (index, -1 for a root); rest_mats (J, 4, 4) bone
    rest matrices in armature space; body_pos (F, B, 3), body_quat (F, B, 4) world poses of
    the bodies named body_names; matrix_world (4, 4) of the armature object.
    """
    rest = np.asarray(rest_mats, float)
    w = np.eye(4) if matrix_world is None else np.asarray(matrix_world, float)
    w_inv = np.linalg.inv(w)
    body_pos = np.asarray(body_pos, float)
    frames, n = body_pos.shape[0], len(names)
    owner = body_of_bones(names, parents, list(body_names))
    missing = [b for b in body_names if b not in set(names)]
    if missing:
        raise ValueError(f"the armature has no bone for the simulated bodies {missing[:5]}")
    rot = rotations.quat_to_matrix(np.asarray(body_quat, float))  # (F, B, 3, 3)
    heads_w = rest[:, :3, 3] @ w[:3, :3].T + w[:3, 3]  # (J, 3)
    t_world = np.tile(np.eye(4), (frames, n, 1, 1))
    moved = owner >= 0
    # The body's own bone fixes T: its rest head goes to body_pos.
    own = np.array([j for j in range(n) if moved[j] and names[j] == body_names[owner[j]]], dtype=int)
    t_body = np.tile(np.eye(4), (frames, len(body_names), 1, 1))
    b_own = owner[own]
    t_body[:, b_own, :3, :3] = rot[:, b_own]
    translation = t_body[..., :3, 3]  # a view: (F, B, 3)
    translation[:, b_own] = body_pos[:, b_own] - np.einsum("fbij,bj->fbi", rot[:, b_own], heads_w[own])
    t_world[:, moved] = t_body[:, owner[moved]]
    t_arm = w_inv @ t_world @ w
    parents = np.asarray(parents, int)
    t_par = np.where((parents >= 0)[None, :, None, None], t_arm[:, np.maximum(parents, 0)], np.eye(4))
    rel = _rigid_inverse(t_par) @ t_arm
    basis = _rigid_inverse(rest)[None] @ rel @ rest[None]
    quats = continuous_quats(rotations.matrix_to_quat(basis[..., :3, :3]))
    return quats, basis[..., :3, 3]


def _rigid_inverse(m):
    """Inverse of rigid 4x4 transforms (..., 4, 4) (rotation part orthonormal)."""
    out = np.zeros_like(m)
    rt = np.swapaxes(m[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rt, m[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def arrow_keys(force, point, newtons_per_metre, min_force=ARROW_MIN_N):
    """Arrow object keys for forces (F, M, 3) N applied at points (F, M, 3) m (world).

    The arrow mesh points along +Z with length 1 m: returns locations (F, M, 3) = the
    points, quaternions (F, M, 4) turning +Z onto the force, scales (F, M, 3) =
    (1, 1, |f| / newtons_per_metre), or 0 (hidden) where |f| < min_force.
    """
    force = np.asarray(force, float)
    mag = np.linalg.norm(force, axis=-1)
    d = force / np.maximum(mag, 1e-12)[..., None]
    z = np.array([0.0, 0.0, 1.0])
    q = np.concatenate([1.0 + d[..., 2:3], np.cross(np.broadcast_to(z, d.shape), d)], axis=-1)
    flip = q[..., 0] < 1e-9  # force straight down: half a turn about x
    q[flip] = [0.0, 1.0, 0.0, 0.0]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where((mag < min_force)[..., None], np.array([1.0, 0.0, 0.0, 0.0]), q)
    if q.shape[0]:
        q = continuous_quats(q)
    visible = mag >= min_force
    scale = np.where(visible[..., None], 1.0, 0.0) * np.ones(3)
    scale[..., 2] *= mag / float(newtons_per_metre)
    return np.asarray(point, float).copy(), q, scale
