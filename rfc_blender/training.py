"""Train RFC from Blender: export the motion into a job, start the worker, follow it.

The jobs known to this Blender live in `JOBS` (job folder -> jobs.JobInfo), filled from the
jobs folder on register and after a .blend loads, so a reopened Blender finds every job
again, a still-running one by its pid. `poll()` is the `bpy.app.timers` function: it only
reads files (status.json, progress.jsonl), refreshes the learning-curve picture and tags
the sidebar for redraw; nothing runs in a thread. In background mode there are no timers:
callers block with `jobs.wait` (batch) or call `poll()` themselves (tests).
"""
import os

import bpy
import bpy.utils.previews
from bpy.app.handlers import persistent

from . import export, jobs, prefs
from .armature_build import FPS_PROP, IMPORT_PROP, SOURCE_PROP
from .engine import mocap

JOBS = {}
POLL_S = 1.0
_previews = None


def curve_previews():
    """The preview collection holding the learning-curve icons (one per job)."""
    global _previews
    if _previews is None:
        _previews = bpy.utils.previews.new()
    return _previews


def curve_icon(info):
    """icon_id of the job's learning curve, redrawn whenever the curve changed.

    The preview gets the 1x pixels themselves (plot.PANEL_SIZE, drawn 1:1 by the panel)
    rather than the 2x PNG beside the job, which a preview would shrink through a
    thumbnail and blur the digits. A preview collection cannot reload a key, so each
    version of the curve gets a new key (and a new icon id, which makes the panel redraw
    it); the previous one is released.
    """
    from . import png

    pcoll = curve_previews()
    key = f"{info.job_dir}|{info.curve_version}"
    if key not in pcoll:
        for old in [k for k in pcoll.keys() if k.startswith(info.job_dir + "|")]:
            del pcoll[old]
        pixels = info.curve_pixels(1)
        preview = pcoll.new(key)
        preview.image_size = (pixels.shape[1], pixels.shape[0])
        preview.image_pixels_float.foreach_set(png.to_blender_pixels(pixels))
    return pcoll[key].icon_id


def curve_image(info):
    """The learning curve at 2x as an image datablock 'RFC Curve <job>' (for the Image Editor)."""
    from . import png

    pixels = info.curve_pixels(2)
    h, w = pixels.shape[:2]
    name = f"RFC Curve {info.name}"
    img = bpy.data.images.get(name)
    if img is None or tuple(img.size) != (w, h):
        if img is not None:
            bpy.data.images.remove(img)
        img = bpy.data.images.new(name, w, h, alpha=True)
    img.pixels.foreach_set(png.to_blender_pixels(pixels))
    img.update()
    return img


def scan(context=None):
    """(Re)load every job under the jobs folder into JOBS; returns the list, newest first."""
    root = prefs.jobs_root(context)
    found = jobs.scan(root)
    for info in found:
        if info.job_dir not in JOBS:
            JOBS[info.job_dir] = info
    for path in [p for p in JOBS if not os.path.isdir(p)]:
        del JOBS[path]
    ensure_polling()
    return sorted_jobs()


def sorted_jobs():
    return sorted(JOBS.values(), key=lambda j: j.name, reverse=True)


def any_active():
    return any(j.state not in jobs.FINAL for j in JOBS.values())


def poll():
    """One polling step (the timer function): refresh unfinished jobs; returns the next interval or None."""
    changed = False
    for info in list(JOBS.values()):
        if info.state in jobs.FINAL and not getattr(info, "_watch", False):
            continue
        info._watch = False
        if info.refresh() or not os.path.exists(os.path.join(info.job_dir, jobs.CURVE_PNG)):
            changed = True
            try:
                info.write_curve_png()
            except OSError:
                pass
            if info.state in jobs.FINAL:
                _evaluate_soon(info)
    if changed:
        _redraw()
    _status_bar()
    return POLL_S if any_active() else None


def _evaluate_soon(info):
    """A job that ended with a policy gets its result.npz computed in the background."""
    if not info.evaluates or not info.has_policy or not jobs.result_is_stale(info.job_dir) or jobs.evaluating(info.job_dir):
        return
    python = info.meta.get("python")
    if python and os.path.exists(python):
        try:
            jobs.start_evaluate(info.job_dir, python)
        except OSError as e:
            print(f"RFC: cannot evaluate {info.name}: {e}")


def _status_bar():
    running = [j for j in JOBS.values() if j.state in (jobs.RUNNING, jobs.STARTING)]
    text = None
    if running:
        j = running[0]
        text = f"RFC {j.name}: {100 * j.fraction:.0f}%" + (
            f", ETA {jobs.format_seconds(j.eta_s)}" if j.eta_s is not None else "")
        if len(running) > 1:
            text += f" (+{len(running) - 1} more)"
    wm = bpy.context.window_manager
    for window in getattr(wm, "windows", []):
        try:
            window.workspace.status_text_set(text)
        except (AttributeError, TypeError, RuntimeError):
            pass


def _redraw():
    wm = bpy.context.window_manager
    for window in getattr(wm, "windows", []):
        for area in window.screen.areas:
            if area.type in ("VIEW_3D", "PREFERENCES"):
                area.tag_redraw()


def ensure_polling():
    """Start the timer if a job needs following (no-op in background mode)."""
    if bpy.app.background or not any_active():
        return
    if not bpy.app.timers.is_registered(poll):
        bpy.app.timers.register(poll, first_interval=POLL_S, persistent=True)


def start(context, obj, action=None, frame_start=None, frame_end=None, mode="implicit", explicit_bodies=(),
          preset="fast", minutes=10.0, iterations=None, seed=0, overrides=None, python=None, job_dir=None,
          from_file=False, motion="auto"):
    """Export obj/action/frames into a new job, start the worker; returns the JobInfo at once.

    Raises RuntimeError (no interpreter) or ValueError (bad armature or range); nothing is
    left on disk then. job_dir: where the job goes (default a new folder in the jobs folder);
    it must not exist yet or be empty. from_file: train on the file an RFC-imported armature
    came from (whole, with its own joint layout) instead of exporting the armature's motion.
    """
    python = prefs.training_python(context, python)
    if action is None and obj is not None and obj.animation_data:
        action = obj.animation_data.action
    unknown = [b for b in explicit_bodies if obj is not None and b not in obj.data.bones]
    if mode == "explicit" and unknown:
        raise ValueError(f"explicit bodies {', '.join(map(repr, unknown))} are not bones of '{obj.name}'")
    source = _source_file(obj) if from_file else None
    if source is None:
        clip = export.armature_to_clip(obj, action=action, frame_start=frame_start, frame_end=frame_end,
                                       scene=context.scene)
    if job_dir is None:
        job_dir = jobs.new_job_dir(prefs.jobs_root(context), obj.name)
    else:
        job_dir = os.path.abspath(job_dir)
        if os.path.isdir(job_dir) and os.listdir(job_dir):
            raise ValueError(f"{job_dir} already holds files: give a new folder (or resume that job)")
        os.makedirs(job_dir, exist_ok=True)
    try:
        scene = context.scene
        if source is None:
            mocap.save_clip(clip, os.path.join(job_dir, "motion.npz"))
            start_frame = frame_start if frame_start is not None else export.action_frame_range(action)[0] \
                if action else scene.frame_start
            clip_file, file_keys = "motion.npz", {}
        else:
            clip_file, file_keys, start_frame = source
        scene_fps = scene.render.fps / scene.render.fps_base
        meta = {"armature": obj.name, "action": action.name if action else "", "frame_start": int(start_frame),
                "scene_fps": scene_fps, "key_fps": float(obj.get(FPS_PROP, scene_fps)) if source else scene_fps, "blend": bpy.data.filepath,
                "python": python, "motion": "file" if source else "armature"}
        config = jobs.job_config(clip_file, mode=mode, explicit_bodies=explicit_bodies, preset=preset,
                                 minutes=minutes, iterations=iterations, seed=seed, overrides=overrides,
                                 motion=motion)
        config.update(file_keys)
        config.setdefault("env", {}).setdefault("num_threads", prefs.get(context).threads)
        if prefs.sampler_section(context):
            config.setdefault("sampler", prefs.sampler_section(context))
        jobs.write_job(job_dir, config, meta)
        jobs.launch(job_dir, python, threads=prefs.get(context).threads)
    except Exception:
        import shutil

        shutil.rmtree(job_dir, ignore_errors=True)
        raise
    info = jobs.JobInfo(job_dir)
    JOBS[info.job_dir] = info
    ensure_polling()
    return info


def _source_file(obj):
    """(clip path, config keys, first scene frame) of the file an RFC import read, or ValueError."""
    import json

    path = obj.get(SOURCE_PROP, "")
    if not path or not os.path.isfile(path):
        raise ValueError(f"'{obj.name}' was not imported from a file that still exists ({path or 'none'}): "
                         "train on the armature's motion instead")
    how = json.loads(obj.get(IMPORT_PROP, "{}") or "{}")
    keys = {k: how[k] for k in ("up_axis", "units", "fps") if how.get(k) not in (None, "", "auto")}
    if how.get("asf"):
        keys["asf"] = how["asf"]
    return path, keys, int(how.get("frame_start", 1))


def resume(context, info, python=None):
    python = prefs.training_python(context, python)
    info.relaunch(python, threads=prefs.get(context).threads)
    info.refresh()
    info._watch = True
    ensure_polling()
    return info


def cancel(info):
    sent = jobs.cancel(info)
    info._watch = True
    return sent


@persistent
def _on_load(_dummy=None):
    try:
        scan()
    except Exception as e:  # a bad jobs folder must not break loading a file
        print(f"RFC: cannot scan the jobs folder: {e}")


def register():
    if _on_load not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.append(_on_load)
    if not bpy.app.background:
        bpy.app.timers.register(_on_load, first_interval=0.5)  # prefs are readable once registered


def unregister():
    global _previews
    if _on_load in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(_on_load)
    if bpy.app.timers.is_registered(poll):
        bpy.app.timers.unregister(poll)
    if _previews is not None:
        bpy.utils.previews.remove(_previews)
        _previews = None
    JOBS.clear()
