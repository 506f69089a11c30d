"""Bake a job's simulated result onto an armature (a new action) and its residual forces as arrows.

Keys are written with `keyframe_points.add` + `foreach_set` through `anim_compat`; the
math is `bake_math`. The result is the simulation's world: its floor is z = 0, and the
reference was lifted by the job's `z_shift_m` so the feet touch it (so the baked motion
sits that much above the source when the source's feet were below z = 0).
"""
import os

import bpy
import numpy as np

from . import anim_compat, bake_math, jobs
from .export import bone_order

FORCES_TAG = "rfc_forces"
"""Custom property of an arrow collection: the job folder its forces come from."""
JOB_PROP = "rfc_job"
"""Custom property on a baked armature object and action: the job folder."""
DEFAULT_N_PER_M = 200.0


def load_result(job_dir, path=None):
    """The arrays of job_dir/result.npz (or of the result file `path`) as a dict (no pickles)."""
    path = path or os.path.join(job_dir, "result.npz")
    with np.load(path, allow_pickle=False) as z:
        out = {k: z[k] for k in z.files}
    out["body_names"] = [str(s) for s in out["body_names"]]
    return out


def ensure_result(job_dir, python):
    """Run `python -m core evaluate` when result.npz is missing or older than the policy it
    plays (its default: best.pt, the best evaluated so far, also while the job still runs)."""
    if jobs.result_is_stale(job_dir):
        if jobs.policy_file(job_dir) is None:
            raise RuntimeError(f"{os.path.basename(job_dir)} has no trained policy yet")
        if not python:
            raise RuntimeError("no training Python to evaluate the policy with (see the add-on's preferences)")
        jobs.evaluate(job_dir, python)
    return load_result(job_dir)


def result_frames(result, meta, scene):
    """Scene frame of each result frame: the job's first frame, stepped at the rate of the
    motion's keys (the scene's rate for an exported motion; the clip's, one key per clip frame,
    for an imported file)."""
    fps = float(result["fps"])
    scene_fps = float(meta.get("key_fps") or scene.render.fps / scene.render.fps_base)
    start = float(meta.get("frame_start", scene.frame_start))
    return start + np.arange(result["body_pos"].shape[0]) * (scene_fps / fps)


def target_object(context, obj, target, job_name):
    """The armature to bake onto: `obj` itself ('SELF') or a new object sharing its armature ('COPY')."""
    if target == "SELF":
        return obj
    copy = obj.copy()
    copy.animation_data_clear()
    copy.name = f"{obj.name}_RFC"
    for coll in obj.users_collection:
        coll.objects.link(copy)
    if not copy.users_collection:
        context.scene.collection.objects.link(copy)
    return copy


def bake_pose(obj, result, frames, action_name):
    """Write a new action on `obj` keying every bone's quaternion and location at `frames`."""
    bones = bone_order(obj.data)
    names = [b.name for b in bones]
    index = {n: i for i, n in enumerate(names)}
    parents = [index[b.parent.name] if b.parent else -1 for b in bones]
    rest = np.array([np.array(b.matrix_local) for b in bones])
    quats, locs = bake_math.pose_keys(names, parents, rest, result["body_names"], result["body_pos"],
                                      result["body_quat"], np.array(obj.matrix_world))
    action, fcurves = anim_compat.new_action(obj, action_name)
    for i, name in enumerate(names):
        pb = obj.pose.bones[name]
        pb.rotation_mode = "QUATERNION"
        pb.scale = (1.0, 1.0, 1.0)
        path = f'pose.bones["{bpy.utils.escape_identifier(name)}"]'
        for k in range(4):
            anim_compat.write_keys(anim_compat.new_fcurve(fcurves, f"{path}.rotation_quaternion", k, name),
                                   frames, quats[:, i, k])
        for k in range(3):
            anim_compat.write_keys(anim_compat.new_fcurve(fcurves, f"{path}.location", k, name), frames, locs[:, i, k])
    return action


def _arrow_mesh():
    """A 1 m arrow along +Z (shaft and cone), shared by every arrow object."""
    mesh = bpy.data.meshes.get("RFC_Arrow")
    if mesh is not None:
        return mesh
    seg, r, rh, zh = 8, 0.012, 0.035, 0.8
    ang = np.arange(seg) * 2 * np.pi / seg
    ring = lambda rad, z: [(rad * np.cos(a), rad * np.sin(a), z) for a in ang]
    verts = ring(r, 0.0) + ring(r, zh) + ring(rh, zh) + [(0.0, 0.0, 1.0), (0.0, 0.0, 0.0)]
    tip, base = 3 * seg, 3 * seg + 1
    faces = []
    for k in range(seg):
        n = (k + 1) % seg
        faces.append((k, n, seg + n, seg + k))            # shaft
        faces.append((2 * seg + k, 2 * seg + n, tip))      # cone
        faces.append((n, k, base))                          # bottom cap
        faces.append((seg + k, seg + n, 2 * seg + n, 2 * seg + k))  # cone base ring
    mesh = bpy.data.meshes.new("RFC_Arrow")
    mesh.from_pydata([tuple(map(float, v)) for v in verts], [], faces)
    mesh.update()
    return mesh


def force_labels(result, job_dir=""):
    """What each residual force acts on: the root body (implicit), the explicit bodies in order."""
    m = result["residual_force"].shape[1]
    if str(result.get("residual_mode", "implicit")) != "explicit":
        return [result["body_names"][0]] * m
    cfg = jobs._read_json(os.path.join(job_dir, "config.json")) if job_dir else None
    names = list(((cfg or {}).get("env") or {}).get("explicit_bodies") or [])
    return names if len(names) == m else [f"explicit body {k}" for k in range(m)]


def bake_arrows(context, result, frames, name, newtons_per_metre=DEFAULT_N_PER_M, job_dir=""):
    """A collection of one keyed arrow object per residual force; returns it (None when there are none)."""
    force, point = result["residual_force"], result["residual_point"]
    if force.ndim != 3 or force.shape[1] == 0:
        return None
    loc, quat, scale = bake_math.arrow_keys(force, point, newtons_per_metre)
    coll = bpy.data.collections.new(f"RFC Forces {name}")
    context.scene.collection.children.link(coll)
    coll[FORCES_TAG] = job_dir
    labels = force_labels(result, job_dir)
    mesh = _arrow_mesh()
    for m in range(force.shape[1]):
        label = labels[m]
        obj = bpy.data.objects.new(f"RFC_Force_{name}_{m}", mesh)
        obj["rfc_force"] = label
        obj.color = (1.0, 0.15, 0.1, 1.0)
        obj.rotation_mode = "QUATERNION"
        coll.objects.link(obj)
        action, fcurves = anim_compat.new_action(obj, f"{obj.name}Action")
        for path, values in (("location", loc[:, m]), ("rotation_quaternion", quat[:, m]), ("scale", scale[:, m])):
            for k in range(values.shape[1]):
                anim_compat.write_keys(anim_compat.new_fcurve(fcurves, path, k, "Force"), frames, values[:, k])
    return coll


def add_mannequin(context, src, dest, job_dir):
    """dest gets src's mannequin (copied), else one from the job's humanoid.xml; returns the objects."""
    from . import mannequin

    if mannequin.mannequin_of(dest):
        return []
    if dest is not src and mannequin.mannequin_of(src):
        return mannequin.copy_mannequin(src, dest)
    xml = os.path.join(job_dir, "humanoid.xml")
    if os.path.exists(xml):
        return mannequin.build_mannequin(context, dest, mannequin.geoms_from_xml(xml))
    return []


def bake_job(context, job_dir, obj=None, target="COPY", arrows=True, newtons_per_metre=DEFAULT_N_PER_M,
             python=None, with_mannequin=True, result=None, name=None, meta=None):
    """Bake job_dir's result; returns (armature object, action, arrow collection or None).

    obj: the armature (default: the one named in the job's blender.json, else the active object).
    target: 'COPY' (a new object named after it) or 'SELF'.
    result/name/meta: bake this result dict (e.g. a synthesis, see synthesis.py) instead of
    job_dir/result.npz, naming the action and arrows after `name`, frames from `meta`
    (frame_start, key_fps) instead of the job's blender.json.
    """
    if meta is None:
        meta = jobs._read_json(os.path.join(job_dir, jobs.META)) or {}
    if obj is None:
        obj = bpy.data.objects.get(meta.get("armature", "")) or context.object
    if obj is None or obj.type != "ARMATURE":
        raise RuntimeError("select the armature to bake onto")
    if result is None:
        result = ensure_result(job_dir, python)
    name = name or os.path.basename(os.path.normpath(job_dir))
    frames = result_frames(result, meta, context.scene)
    dest = target_object(context, obj, target, name)
    try:
        action = bake_pose(dest, result, frames, f"{obj.name}_RFC_{name}")
    except Exception:
        if dest is not obj:
            bpy.data.objects.remove(dest)
        raise
    action[JOB_PROP] = job_dir
    dest[JOB_PROP] = job_dir
    if with_mannequin:
        add_mannequin(context, obj, dest, job_dir)
    coll = bake_arrows(context, result, frames, name, newtons_per_metre, job_dir) if arrows else None
    scene = context.scene
    scene.frame_end = max(scene.frame_end, int(np.ceil(frames[-1])))
    return dest, action, coll


def force_collections():
    return [c for c in bpy.data.collections if FORCES_TAG in c]


def show_forces(visible):
    """Show or hide every residual-force collection (viewport and render)."""
    for coll in force_collections():
        coll.hide_viewport = not visible
        coll.hide_render = not visible


def job_metrics(job_dir):
    return jobs._read_json(os.path.join(job_dir, "metrics.json"))

