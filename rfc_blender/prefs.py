"""Add-on preferences: the training interpreter, its environment, the jobs folder, CPU threads,
the Ray cluster crowds are spread over.

When the add-on is registered from the source tree (tests, the bpy module in plain Python)
it is not an enabled add-on, so `get()` falls back to `FALLBACK`, an object with the same
fields that batch scripts and tests may set.
"""
import os
import sys
import threading

import bpy
from bpy.props import IntProperty, StringProperty

from . import TESTED_BLENDER, env_install, jobs

ADDON_ID = __package__.rsplit(".", 1)[0] if "." in __package__ else __package__
"""The add-on's module name: `bl_ext.<repo>.rfc_blender` installed, `rfc_blender` in the source tree."""


MAX_DEFAULT_THREADS = 8
"""A cap, not a measured optimum (only 1 and 2 were measured): the fast preset's 32 envs
split into shards of 4 at 8 workers, while the learner's update stays on one core."""


def default_threads():
    """CPU threads a new training job uses unless the user says otherwise: every core this
    process may run on, up to MAX_DEFAULT_THREADS. One thread (the default until session 9)
    left a second core idle: on the 2-core machine a 75-second job of 05_06 trained 180-193 k
    samples on 1 thread and 246-291 k on 2 (two interleaved rounds, 1.3-1.6x)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # macOS and Windows have no affinity mask
        cores = os.cpu_count() or 1
    return max(1, min(cores, MAX_DEFAULT_THREADS))


DEFAULT_THREADS = default_threads()


class _Fallback:
    python_path = ""
    jobs_dir = ""
    threads = DEFAULT_THREADS
    wheel_dir = ""
    ray_address = ""
    ray_workers = 0


FALLBACK = _Fallback()
LAST_CHECK = {}
"""The last 'Check training environment' report (shown in the preferences)."""
INSTALL = {"state": "idle", "log": "", "message": "", "lines": []}
"""The running or last 'Install training environment' (written by its thread, read by a timer)."""


def training_python(context=None, python=None):
    """`python` if given, else the interpreter training would use, checked (jobs.usable_interpreter);
    RuntimeError saying in one line why there is none."""
    if python:
        return python
    p = get(context)
    return jobs.usable_interpreter(bpy.path.abspath(p.python_path) if p.python_path else "", installed_venv=venv_dir())


def sampler_section(context=None):
    """The `sampler` section new training jobs get: Ray when a cluster and workers are set, else
    None (the engine's default: one worker process per CPU thread when there are 2 or more,
    core.sampling.config.sampler_from_config)."""
    p = get(context)
    address, workers = (getattr(p, "ray_address", "") or "").strip(), int(getattr(p, "ray_workers", 0) or 0)
    if not address or workers < 1:
        return None
    return {"backend": "ray", "workers": workers, "address": address}


def get(context=None):
    context = context or bpy.context
    addon = context.preferences.addons.get(ADDON_ID)
    return addon.preferences if addon is not None and addon.preferences is not None else FALLBACK


def user_dir():
    """The extension's own writable folder (`bpy.utils.extension_path_user`), created if needed."""
    try:
        return bpy.utils.extension_path_user(ADDON_ID, create=True)
    except ValueError:  # not installed as an extension (source tree): the same place by hand
        path = os.path.join(bpy.utils.user_resource("EXTENSIONS"), ".user", "source", ADDON_ID)
        os.makedirs(path, exist_ok=True)
        return path


def jobs_root(context=None):
    p = get(context)
    root = bpy.path.abspath(p.jobs_dir) if p.jobs_dir else os.path.join(user_dir(), "jobs")
    os.makedirs(root, exist_ok=True)
    return root


def venv_dir():
    return os.path.join(user_dir(), "venv")


def interpreter(context=None):
    """(python, how) for the worker, or (None, why not): see jobs.detect_interpreter."""
    p = get(context)
    path = bpy.path.abspath(p.python_path) if p.python_path else ""
    return jobs.detect_interpreter(path, installed_venv=venv_dir())


def check_environment(context=None):
    """A report dict {ok, python, how, message, lines} of the interpreter training would use."""
    python, how = interpreter(context)
    p = get(context)
    if python is None:
        report = {"ok": False, "python": None, "how": how, "message": how}
        tried = [sys.executable, jobs.venv_python(venv_dir()), jobs.project_venv_python()]
        lines = [how] + [f"  {c}: {jobs.check_interpreter(c)['message']}" for c in tried if c]
    else:
        info = jobs.check_interpreter(python, use_cache=False)
        report = {"ok": info["ok"], "python": python, "how": how, "message": info["message"],
                  "missing": info["missing"]}
        lines = [f"Training Python ({how}): {info['message']}"]
    if not report["ok"]:
        lines.append("Fix: press 'Install training environment' (needs Online Access, or a local wheel "
                     "folder), or set 'Python for training' to an interpreter with "
                     + " ".join(f"{m}=={v}" for m, v in jobs.PINS.items()))
    lines.append(f"Jobs folder: {jobs_root(context)}; CPU threads: {p.threads}")
    report["lines"] = lines
    LAST_CHECK.clear()
    LAST_CHECK.update(report)
    return report


# ---------------------------------------------------------------------------- installing

def install_plan(context=None, base_python=None):
    """What 'Install training environment' would install for Blender's Python, and why
    (env_install.plan; Ray when the preferences name a Ray Cluster). ValueError for an untested Python."""
    version, system, machine = env_install.base_info(base_python)
    ray = bool((getattr(get(context), "ray_address", "") or "").strip())
    return env_install.plan(version, system, machine, ray=ray)


def plan_lines(context=None):
    """The preferences' lines on the training environment: what is chosen and why, or why none is."""
    try:
        return install_plan(context)["reasons"]
    except ValueError as err:
        return [str(err)]


def install_refusal(wheel_dir=""):
    """Why installing is not allowed now (None when it is): Blender's Online Access setting.

    A local wheel folder needs no network (pip runs with --no-index), so it is allowed offline.
    """
    if wheel_dir:
        return None
    if not getattr(bpy.app, "online_access", True):
        return ("Online access is disabled (Preferences > System > Network > Allow Online Access): enable it "
                "to download mujoco and torch, or set a local wheel folder")
    return None


def run_install(venv, packages, index=None, wheel_dir="", dry_run=False, base_python=None):
    """Build the training venv (env_install.install, atomic), blocking; returns (ok, message, log).

    Touches no bpy (it runs in a thread): the plan's packages and torch `index` come from the
    caller. A wheel folder replaces every index (pip --no-index).
    """
    INSTALL["lines"] = lines = []  # filled as the steps finish: the preferences show the last one
    ok, message, log = env_install.install(venv, packages, base_python=base_python, wheel_dir=wheel_dir,
                                           index=None if wheel_dir else index, dry_run=dry_run, log=lines)
    jobs._check_cache.pop(jobs.venv_python(venv), None)
    return ok, message, log


def start_install(venv, packages, index=None, wheel_dir="", dry_run=False):
    """run_install in a thread; INSTALL tells how it goes."""
    if INSTALL["state"] == "running":
        return False

    def work():
        ok, message, log = run_install(venv, packages, index, wheel_dir, dry_run)
        INSTALL.update(state="done" if ok else "failed", message=message, log=log)

    INSTALL.update(state="running", message="installing...", log="")
    threading.Thread(target=work, daemon=True).start()
    return True


# ---------------------------------------------------------------------------- UI

class RFC_OT_check_environment(bpy.types.Operator):
    """Check that the Python used for training can import numpy, mujoco and torch, and say how to fix it"""

    bl_idname = "rfc.check_environment"
    bl_label = "Check Training Environment"

    def execute(self, context):
        report = check_environment(context)
        for line in report["lines"]:
            self.report({"INFO"} if report["ok"] else {"WARNING"}, line)
        return {"FINISHED"}


class RFC_OT_install_environment(bpy.types.Operator):
    """Create a Python environment in the extension's user folder and install the pinned mujoco, torch and numpy (and Ray when a Ray Cluster is set)"""

    bl_idname = "rfc.install_environment"
    bl_label = "Install Training Environment"

    packages: StringProperty(name="Packages", default="", options={"HIDDEN", "SKIP_SAVE"},
                             description="Space-separated requirements (default: the pinned mujoco, torch, numpy)")
    dry_run: bpy.props.BoolProperty(default=False, options={"HIDDEN", "SKIP_SAVE"})

    def execute(self, context):
        p = get(context)
        wheel_dir = bpy.path.abspath(p.wheel_dir) if p.wheel_dir else ""
        refusal = install_refusal(wheel_dir)
        if refusal:
            self.report({"ERROR"}, refusal)
            return {"CANCELLED"}
        try:
            plan = install_plan(context)
        except ValueError as err:  # a Python without tested pins
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        packages = self.packages.split() or [f"{m}=={v}" for m, v in plan["pins"].items()]
        index = plan["torch_index"]
        if bpy.app.background:  # no timers: install now
            INSTALL.update(state="running")
            ok, message, log = run_install(venv_dir(), packages, index, wheel_dir, self.dry_run)
            INSTALL.update(state="done" if ok else "failed", message=message, log=log)
            self.report({"INFO"} if ok else {"ERROR"}, message)
            return {"FINISHED"} if ok else {"CANCELLED"}
        if not start_install(venv_dir(), packages, index, wheel_dir, self.dry_run):
            self.report({"WARNING"}, "an installation is already running")
            return {"CANCELLED"}
        bpy.app.timers.register(_install_poll, first_interval=1.0)
        self.report({"INFO"}, f"installing {' '.join(packages)} into {venv_dir()} (this takes minutes)")
        return {"FINISHED"}


def _install_poll():
    for window in getattr(bpy.context.window_manager, "windows", []):
        for area in window.screen.areas:
            if area.type == "PREFERENCES":
                area.tag_redraw()
    return 1.0 if INSTALL["state"] == "running" else None


class RFCPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_ID

    python_path: StringProperty(name="Python for Training", subtype="FILE_PATH", default="",
                                description="Interpreter that runs the training worker; empty: Blender's own if it "
                                            "has mujoco and torch, else the installed environment, else the "
                                            "project's .venv")
    jobs_dir: StringProperty(name="Jobs Folder", subtype="DIR_PATH", default="",
                             description="Where training jobs are written; empty: the extension's user folder")
    threads: IntProperty(name="CPU Threads", default=DEFAULT_THREADS, min=1, max=256,
                         description="CPU cores a training job uses (default: this machine's, up to 8): with 2 "
                                     "or more, its environments are split over that many worker processes")
    wheel_dir: StringProperty(name="Local Wheel Folder", subtype="DIR_PATH", default="",
                              description="Install from this folder of wheels only (pip --no-index), no download")
    ray_address: StringProperty(name="Ray Cluster", default="",
                                description="Bake Crowd runs the characters' synthesis as Ray tasks on this cluster "
                                            "(auto, HOST:6379 or ray://HOST:10001; needs Ray in the training "
                                            "Python, README 'Scaling out on Ray'); empty: worker processes here")
    ray_workers: IntProperty(name="Ray Sampling Workers", default=0, min=0, max=1024,
                             description="With a Ray Cluster: new training jobs (Train RFC, the synthesizer's "
                                         "control policy) split their environments over this many Ray actors; "
                                         "0: training stays in the local worker process")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "python_path")
        layout.prop(self, "jobs_dir")
        layout.prop(self, "threads")
        layout.prop(self, "wheel_dir")
        layout.prop(self, "ray_address")
        layout.prop(self, "ray_workers")
        row = layout.row()
        row.operator(RFC_OT_check_environment.bl_idname, icon="CHECKMARK")
        row.operator(RFC_OT_install_environment.bl_idname, icon="IMPORT")
        if LAST_CHECK:
            box = layout.box()
            for line in LAST_CHECK["lines"]:
                box.label(text=line, icon="CHECKMARK" if LAST_CHECK["ok"] else "ERROR")
        box = layout.box()
        box.label(text="Training environment the install creates:")
        for line in plan_lines(context):
            box.label(text=line)
        box.label(text="Tested with Blender " + ", ".join(TESTED_BLENDER))
        if INSTALL["state"] != "idle":
            layout.label(text=f"Install: {INSTALL['state']} {INSTALL['message']}")
            if INSTALL["state"] == "running" and INSTALL["lines"]:  # the step pip is on
                layout.label(text=next((s for s in reversed(INSTALL["lines"]) if s.startswith("$ ")), "")[-120:])


CLASSES = (RFC_OT_check_environment, RFC_OT_install_environment, RFCPreferences)


register, unregister = bpy.utils.register_classes_factory(CLASSES)
