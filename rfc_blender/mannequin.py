"""The mannequin: the humanoid's collision shapes (capsules, boxes, spheres) as meshes on the bones.

One mesh object per humanoid body, bone-parented to the bone of the same name, so a bare
mocap armature shows (and renders) the body MuJoCo simulates. A body's frame is its
joint's head, world-aligned at rest (core's convention), so the shapes are placed in the
rest pose and ride along with the bone: world = bone_posed @ bone_rest^-1 @ shape_rest.

The shapes come from `core.humanoid.build(clip)` when mujoco imports in Blender's own
Python, else from the training interpreter in a subprocess, or from a job's humanoid.xml
(plain XML parsing, no mujoco).
"""
import json
import os
import subprocess
import tempfile
import xml.etree.ElementTree as ET

import bpy
import numpy as np
from mathutils import Matrix

from . import jobs
from .engine import mocap, rotations

TAG = "rfc_mannequin"
"""Custom property of a mannequin mesh object: the armature object it belongs to."""
COLOR = (0.75, 0.6, 0.45, 1.0)
_TYPES = {2: "sphere", 3: "capsule", 6: "box"}  # mjtGeom values

GEOM_SCRIPT = r"""
import json, sys
from core.mocap import load
from core.humanoid import build
hum = build(load(sys.argv[1]))
m = hum.model
out = {}
for p, bid in zip(hum.plan, hum.body_ids):
    ids = [g for g in range(m.ngeom) if m.geom_bodyid[g] == bid]
    out[p.name] = [[int(m.geom_type[g]), m.geom_size[g].tolist(), m.geom_pos[g].tolist(), m.geom_quat[g].tolist()]
                   for g in ids]
print("RFC_GEOMS " + json.dumps(out))
"""


def geoms_from_model(hum):
    """{body name: [(type, size (3,), pos (3,), quat (4,))]} of a core Humanoid (body frames)."""
    m = hum.model
    out = {}
    for p, bid in zip(hum.plan, hum.body_ids):
        out[p.name] = [(_TYPES.get(int(m.geom_type[g]), "sphere"), m.geom_size[g].copy(), m.geom_pos[g].copy(),
                        m.geom_quat[g].copy()) for g in range(m.ngeom) if m.geom_bodyid[g] == bid]
    return out


def geoms_from_xml(path):
    """The same dict from an MJCF file (a job's humanoid.xml)."""
    out = {}

    def floats(el, key, default):
        return np.array([float(v) for v in el.get(key).split()]) if el.get(key) else np.array(default, float)

    for body in ET.parse(path).getroot().iter("body"):
        shapes = []
        for g in body.findall("geom"):
            size = np.zeros(3)
            s = floats(g, "size", [0.0])
            size[:len(s)] = s
            shapes.append((g.get("type", "sphere"), size, floats(g, "pos", [0, 0, 0]), floats(g, "quat", [1, 0, 0, 0])))
        out[body.get("name")] = shapes
    return out


def humanoid_geoms(clip, python=None):
    """Shapes of the humanoid of `clip`: in-process when mujoco imports, else via `python`."""
    try:
        if "." in __package__:
            from ..core.humanoid import build
        else:
            from core.humanoid import build
    except ImportError:
        build = None
    if build is not None:
        return geoms_from_model(build(clip))
    if not python:
        raise RuntimeError("the mannequin needs mujoco (Blender's Python lacks it and no training Python is set)")
    with tempfile.TemporaryDirectory() as tmp:
        path = mocap.save_clip(clip, os.path.join(tmp, "clip.npz"))
        proc = subprocess.run([python, "-c", GEOM_SCRIPT, path], capture_output=True, text=True, timeout=300,
                              cwd=jobs.ENGINE_ROOT, env=jobs._worker_env(1))
    line = next((s for s in proc.stdout.splitlines() if s.startswith("RFC_GEOMS ")), None)
    if line is None:
        raise RuntimeError(f"building the mannequin failed: {jobs._last_error(proc.stderr)}")
    raw = json.loads(line[len("RFC_GEOMS "):])
    return {b: [(_TYPES.get(t, "sphere"), np.array(s), np.array(p), np.array(q)) for t, s, p, q in shapes]
            for b, shapes in raw.items()}


def _capsule(radius, half, segments=12, rings=4):
    """Vertices (n, 3) and quad/tri faces of a capsule along z (half = half-length of the cylinder)."""
    verts, faces = [], []
    ang = np.arange(segments) * 2 * np.pi / segments
    profile = []  # (ring radius, z) from bottom to top
    for k in range(rings, 0, -1):
        a = np.pi / 2 * k / rings
        profile.append((radius * np.cos(a), -half - radius * np.sin(a)))
    profile += [(radius, -half), (radius, half)]
    for k in range(1, rings + 1):
        a = np.pi / 2 * k / rings
        profile.append((radius * np.cos(a), half + radius * np.sin(a)))
    profile = profile[1:-1]  # the poles are single vertices
    for r, z in profile:
        verts += [(r * np.cos(t), r * np.sin(t), z) for t in ang]
    bottom, top = len(verts), len(verts) + 1
    verts += [(0.0, 0.0, -half - radius), (0.0, 0.0, half + radius)]
    for ring in range(len(profile) - 1):
        for s in range(segments):
            a, b = ring * segments + s, ring * segments + (s + 1) % segments
            faces.append((a, b, b + segments, a + segments))
    last = (len(profile) - 1) * segments
    for s in range(segments):
        faces.append(((s + 1) % segments, s, bottom))
        faces.append((last + s, last + (s + 1) % segments, top))
    return np.array(verts), faces


def _box(half):
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return signs * np.asarray(half, float)[:3], faces


def shape_mesh(shapes):
    """One body's shapes merged into (vertices (n, 3) in the body frame, faces)."""
    verts, faces = [], []
    for kind, size, pos, quat in shapes:
        if kind == "box":
            v, f = _box(size)
        elif kind == "capsule":
            v, f = _capsule(size[0], size[1])
        else:
            v, f = _capsule(size[0], 0.0)
        v = v @ rotations.quat_to_matrix(np.asarray(quat, float)).T + np.asarray(pos, float)
        base = sum(len(x) for x in verts)
        verts.append(v)
        faces += [tuple(i + base for i in face) for face in f]
    return (np.concatenate(verts) if verts else np.zeros((0, 3))), faces


def build_mannequin(context, arm_obj, geoms, collection=None):
    """Mesh objects for `geoms` ({body: shapes}) bone-parented to arm_obj; returns them.

    Bodies without a bone of their name are skipped.
    """
    collection = collection or (arm_obj.users_collection[0] if arm_obj.users_collection else context.scene.collection)
    w = np.array(arm_obj.matrix_world)
    out = []
    for body, shapes in geoms.items():
        bone = arm_obj.data.bones.get(body)
        if bone is None or not shapes:
            continue
        verts, faces = shape_mesh(shapes)
        mesh = bpy.data.meshes.new(f"{arm_obj.name}_{body}_shape")
        mesh.from_pydata([tuple(map(float, v)) for v in verts], [], faces)
        mesh.update()
        for poly in mesh.polygons:
            poly.use_smooth = True
        obj = bpy.data.objects.new(f"{arm_obj.name}_{body}_shape", mesh)
        obj[TAG] = arm_obj.name
        obj.color = COLOR
        collection.objects.link(obj)
        head_world = w[:3, :3] @ np.array(bone.head_local) + w[:3, 3]
        tail_rest = w @ np.array(bone.matrix_local) @ np.array(Matrix.Translation((0.0, bone.length, 0.0)))
        obj.parent = arm_obj
        obj.parent_type = "BONE"
        obj.parent_bone = body
        obj.matrix_parent_inverse = Matrix(np.linalg.inv(tail_rest).tolist())
        obj.matrix_basis = Matrix.Translation(tuple(head_world))
        out.append(obj)
    return out


def mannequin_of(arm_obj):
    return [o for o in arm_obj.children if o.get(TAG) == arm_obj.name]


def copy_mannequin(src_obj, dest_obj):
    """Give dest_obj (a copy of src_obj sharing its bones) copies of src_obj's mannequin meshes."""
    out = []
    for o in mannequin_of(src_obj):
        c = o.copy()
        c.parent = dest_obj
        c.parent_type, c.parent_bone = "BONE", o.parent_bone
        c.matrix_parent_inverse = o.matrix_parent_inverse.copy()
        c.matrix_basis = o.matrix_basis.copy()
        c[TAG] = dest_obj.name
        c.name = o.name.replace(src_obj.name, dest_obj.name, 1)
        for coll in dest_obj.users_collection:
            coll.objects.link(c)
        out.append(c)
    return out
