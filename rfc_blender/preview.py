"""Pictures a headless run leaves behind: a filmstrip of a baked result and the learning curve.

The filmstrip renders a handful of frames with the Workbench engine (it renders headless,
on the CPU with a software GL, in about 2 s a frame) from a side camera that follows the
simulated pelvis, and puts them side by side. Object colours tell the simulated mannequin
(skin), the reference one (blue, the source armature with its own action) and the
residual-force arrows (red) apart.
"""
import os
import tempfile

import bpy
import numpy as np

from . import bake, jobs, png

REFERENCE_COLOR = (0.35, 0.55, 0.9, 1.0)
TILT = 0.25
"""Radians the preview camera looks down."""


def _camera(scene, height, view):
    """An orthographic camera looking horizontally along `view` (unit (2,))."""
    cam_data = bpy.data.cameras.new("RFC_Preview_Camera")
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = 1.5 * height
    cam = bpy.data.objects.new("RFC_Preview_Camera", cam_data)
    scene.collection.objects.link(cam)
    # -Z of the camera along view, tilted down by TILT so the floor shows
    cam.rotation_euler = (np.pi / 2 - TILT, 0.0, float(np.arctan2(-view[0], view[1])))
    return cam


def _view_direction(pelvis):
    """Look at the motion from its side: perpendicular to the pelvis' travel (default +Y)."""
    travel = pelvis[-1, :2] - pelvis[0, :2]
    if np.linalg.norm(travel) < 0.2:
        return np.array([0.0, 1.0])
    t = travel / np.linalg.norm(travel)
    return np.array([-t[1], t[0]])


def _floor(scene, pos):
    """A temporary grey floor at z = 0 (the simulation's) under the whole motion."""
    lo, hi = pos[..., :2].min(axis=(0, 1)) - 2.0, pos[..., :2].max(axis=(0, 1)) + 2.0
    mesh = bpy.data.meshes.new("RFC_Preview_Floor")
    mesh.from_pydata([(lo[0], lo[1], 0.0), (hi[0], lo[1], 0.0), (hi[0], hi[1], 0.0), (lo[0], hi[1], 0.0)], [],
                     [(0, 1, 2, 3)])
    floor = bpy.data.objects.new("RFC_Preview_Floor", mesh)
    floor.color = (0.55, 0.55, 0.55, 1.0)
    scene.collection.objects.link(floor)
    return floor


def _only_rfc_renders():
    """Hide from the render everything but mannequins and force arrows; returns what to restore."""
    from .mannequin import TAG

    arrows = {o.name for c in bake.force_collections() for o in c.objects}
    hidden = []
    for o in bpy.data.objects:
        if o.type == "MESH" and TAG not in o and o.name not in arrows and not o.hide_render:
            o.hide_render = True
            hidden.append(o.name)
    return hidden


def _read_png(path):
    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    buf = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(buf)
    bpy.data.images.remove(img)
    return (np.clip(buf.reshape(h, w, 4)[::-1], 0, 1) * 255).astype(np.uint8)


def filmstrip(context, job_dir, out_png, count=5, size=(240, 320), reference=None):
    """Render `count` frames of the baked result of job_dir side by side into out_png; returns the path.

    reference: the source armature object, drawn in blue (its mannequin), when given.
    """
    scene = context.scene
    result = bake.load_result(job_dir)
    meta = jobs._read_json(os.path.join(job_dir, jobs.META)) or {}
    frames = bake.result_frames(result, meta, scene)
    pick = np.unique(np.linspace(0, len(frames) - 1, max(1, count)).round().astype(int))
    pos = result["body_pos"]
    height = float(max(pos[..., 2].max() - min(pos[..., 2].min(), 0.0), 0.5)) + 0.2
    saved = _render_state(scene)
    view = _view_direction(pos[:, 0])
    cam = _camera(scene, height, view)
    hidden = _only_rfc_renders()
    floor = _floor(scene, pos)
    colors = {}
    if reference is not None:
        from .mannequin import mannequin_of

        for o in mannequin_of(reference):
            colors[o.name] = tuple(o.color)
            o.color = REFERENCE_COLOR
    look = np.array([view[0] * np.cos(TILT), view[1] * np.cos(TILT), -np.sin(TILT)])

    def aim(k):  # follow the pelvis
        pelvis = pos[k, 0]
        cam.location = tuple(map(float, np.array([pelvis[0], pelvis[1], 0.5 * height - 0.2]) - 10.0 * look))

    try:
        _render_strip(scene, cam, [(frames[k], lambda k=k: aim(k)) for k in pick], size, out_png)
    finally:
        for name, color in colors.items():
            bpy.data.objects[name].color = color
        _clean_up(scene, saved, cam, floor, hidden)
    return out_png


def _render_strip(scene, cam, shots, size, out_png):
    """Render shots [(scene frame, aim the camera: () -> None)] with Workbench, side by side into out_png."""
    tiles = []
    scene.render.engine = "BLENDER_WORKBENCH"
    shading = scene.display.shading
    shading.light, shading.color_type = "STUDIO", "OBJECT"
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.camera = cam
    with tempfile.TemporaryDirectory() as tmp:
        for k, (frame, aim) in enumerate(shots):
            scene.frame_set(int(round(frame)))
            aim()
            path = os.path.join(tmp, f"tile_{k:05d}.png")
            scene.render.filepath = path
            bpy.ops.render.render(write_still=True)
            tiles.append(_read_png(path))
    strip = np.concatenate(tiles, axis=1)
    strip[:, [t * size[0] for t in range(1, len(tiles))]] = (20, 20, 20, 255)
    png.write_png(out_png, strip)


def _render_state(scene):
    return (scene.render.engine, scene.render.resolution_x, scene.render.resolution_y,
            scene.render.resolution_percentage, scene.render.filepath, scene.camera, scene.frame_current)


def _clean_up(scene, saved, cam, floor, hidden):
    """Remove the preview's camera and floor and restore the render settings and hidden objects."""
    bpy.data.objects.remove(cam)
    mesh = floor.data
    bpy.data.objects.remove(floor)
    bpy.data.meshes.remove(mesh)
    (scene.render.engine, scene.render.resolution_x, scene.render.resolution_y,
     scene.render.resolution_percentage, scene.render.filepath, scene.camera, frame) = saved
    scene.frame_set(frame)
    for name in hidden:
        bpy.data.objects[name].hide_render = False


def crowd_filmstrip(context, collection, out_png, count=4, size=(480, 320)):
    """Render `count` frames spread over the baked actions of a crowd (a CrowdBake collection),
    the whole crowd in view from above at an angle, side by side; returns the path."""
    scene = context.scene
    arms = [o for o in collection.objects if o.type == "ARMATURE"]
    if not arms:
        raise ValueError(f"{collection.name} holds no characters")
    ranges = [o.animation_data.action.frame_range for o in arms if o.animation_data and o.animation_data.action]
    start, end = (min(r[0] for r in ranges), max(r[1] for r in ranges)) if ranges else (scene.frame_start,
                                                                                      scene.frame_end)
    frames = np.unique(np.linspace(start, end, max(1, count)).round())
    saved = _render_state(scene)
    roots = []
    for f in frames:  # where the characters' roots are: the area the camera must hold
        scene.frame_set(int(f))
        roots.append([list(o.matrix_world @ o.pose.bones[0].head) for o in arms])
    roots = np.array(roots)
    lo, hi = roots[..., :2].min(axis=(0, 1)) - 1.0, roots[..., :2].max(axis=(0, 1)) + 1.0
    centre, extent = (lo + hi) / 2, float(max(hi - lo)) + 2.0
    view = np.array([0.0, 1.0])
    cam = _camera(scene, extent / 1.5, view)
    cam.rotation_euler = (np.pi / 4, 0.0, 0.0)  # looking along +Y, 45 degrees down
    cam.location = (float(centre[0]), float(centre[1] - 20.0), 20.0)
    hidden = _only_rfc_renders()
    for o in bpy.data.objects:  # and the rig the crowd was copied from (it stands in its rest pose)
        if o.type == "MESH" and o.parent is not None and o.parent not in arms and not o.hide_render:
            o.hide_render = True
            hidden.append(o.name)
    floor = _floor(scene, roots)
    try:
        _render_strip(scene, cam, [(f, lambda: None) for f in frames], size, out_png)
    finally:
        _clean_up(scene, saved, cam, floor, hidden)
    return out_png


def curve_png(job_dir, out_png=None):
    """The job's learning curve as a 2x PNG (default: job_dir/learning_curve.png)."""
    info = jobs.open_job(job_dir)
    path = out_png or os.path.join(job_dir, jobs.CURVE_PNG)
    png.write_png(path, info.curve_pixels(2))
    return path
