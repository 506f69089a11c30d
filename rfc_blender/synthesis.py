"""Train Motion Synthesizer, Bake Synthesis and Bake Crowd (the dual policy of Sec. 5) from Blender.

Training is one job of two stages (synth_jobs, synth_worker) followed by the same poller,
job list, curve, cancel and resume as Train RFC (training.JOBS). Baking runs
`core synthesize` (synth_jobs) and bakes its result.npz with Bake Physics' code
(bake.bake_job: pose keys and residual-force arrows).

The synthesized bodies are the humanoid's, named after the joints of the clips' skeleton
(the kinematic model's data set), so the armature baked onto must have that skeleton (e.g.
imported from one of the files, or the rig the actions were exported from): keys go to
bones by name. A synthesizer that ships with the add-on (bundled.py) brings its rig: when
the armature given is not of its skeleton, `rig_for` finds or imports it.

A crowd: `CrowdBake` synthesizes K characters (seeds seed*1000 + k) in parallel worker
processes (at most the CPU-threads preference at once, several seeds each: synth_many), and
as each result arrives bakes it onto a copy of the rig in the collection "RFC Crowd <rig>": the armature object copied
(sharing its armature data), its meshes as linked duplicates (sharing mesh data), the
placement (grid or scatter, facing) as the object's transform (crowd_math). When characters
fail (a worker killed, a seed's error), `on_failure` chooses: "bake-others" bakes the rest as
they arrive; "bake-none" holds the results until all are in and, if any failed, adds nothing
to the scene (the collection and a rig imported for it are removed). `failure_line()` says
which characters failed, in one line.
"""
import glob
import os
import time

import bpy
import numpy as np

from . import bake, bundled, crowd_math, export, jobs, mannequin, prefs, synth_jobs, training
from .engine import mocap

CROWD_TAG = "rfc_crowd"
"""Custom property of a crowd collection and its characters: the job folder."""
SEED_PROP = "rfc_seed"
ON_FAILURE = ("bake-others", "bake-none")
"""What Bake Crowd does when characters fail: bake the others, or nothing at all."""


def folder_clips(folder):
    """(motion files, asf) of a folder: its .bvh files, else its .amc files with the folder's one .asf."""
    folder = os.path.abspath(bpy.path.abspath(folder))
    if not os.path.isdir(folder):
        raise ValueError(f"{folder}: no such folder")
    bvh = sorted(glob.glob(os.path.join(folder, "*.bvh")) + glob.glob(os.path.join(folder, "*.BVH")))
    if bvh:
        return bvh, ""
    amc = sorted(glob.glob(os.path.join(folder, "*.amc")))
    asf = sorted(glob.glob(os.path.join(folder, "*.asf")))
    if amc and len(asf) == 1:
        return amc, asf[0]
    if amc:
        raise ValueError(f"{folder} holds .amc files but {len(asf)} .asf skeletons (it needs exactly one)")
    raise ValueError(f"{folder} holds no .bvh or .amc files")


def start_training(context, obj=None, actions=(), clips=(), asf="", minutes=10.0, iterations=None, seed=0,
                   mode="implicit", overrides=None, python=None, job_dir=None, name=None):
    """Export `actions` of armature `obj` (or take the motion files `clips`) into a new job and
    start its two-stage worker; returns the SynthJobInfo at once. Raises RuntimeError / ValueError."""
    python = prefs.training_python(context, python)
    actions = [a for a in actions if a is not None]
    if not actions and not clips:
        raise ValueError("give the actions (or a folder of motion files) to learn from")
    if actions and (obj is None or obj.type != "ARMATURE"):
        raise ValueError("exporting actions needs the armature that plays them")
    if actions and len(actions) < 2:
        raise ValueError("a motion synthesizer learns from several clips: give at least two actions")
    exported = [(a.name, export.armature_to_clip(obj, action=a, scene=context.scene)) for a in actions]
    if job_dir is None:
        job_dir = jobs.new_job_dir(prefs.jobs_root(context), f"synth_{name or (obj.name if obj else 'clips')}")
    else:
        job_dir = os.path.abspath(job_dir)
        if os.path.isdir(job_dir) and os.listdir(job_dir):
            raise ValueError(f"{job_dir} already holds files: give a new folder (or resume that job)")
        os.makedirs(job_dir, exist_ok=True)
    try:
        files = [os.path.abspath(c) for c in clips]
        if exported:
            os.makedirs(os.path.join(job_dir, "clips"))
            for k, (action_name, clip) in enumerate(exported):
                path = os.path.join(job_dir, "clips", f"{k:03d}_{jobs.slug(action_name)}.npz")
                mocap.save_clip(clip, path)
                files.append(path)
        scene = context.scene
        scene_fps = scene.render.fps / scene.render.fps_base
        meta = {"kind": "synth", "armature": obj.name if obj is not None else "", "python": python,
                "actions": [a.name for a in actions], "scene_fps": scene_fps, "blend": bpy.data.filepath}
        config = synth_jobs.job_config(files, asf=asf, minutes=minutes, iterations=iterations, seed=seed, mode=mode,
                                       overrides=overrides)
        threads = prefs.get(context).threads
        config["control"].setdefault("env", {}).setdefault("num_threads", threads)
        if prefs.sampler_section(context):
            config["control"].setdefault("sampler", prefs.sampler_section(context))
        jobs.write_job(job_dir, config, meta)
        synth_jobs.launch(job_dir, python, threads=threads)
    except Exception:
        import shutil

        shutil.rmtree(job_dir, ignore_errors=True)
        raise
    info = synth_jobs.SynthJobInfo(job_dir)
    training.JOBS[info.job_dir] = info
    training.ensure_polling()
    return info


def synth_meta(context):
    """Frames of a synthesis: from the scene's start, one key per scene frame of the result's time."""
    scene = context.scene
    return {"frame_start": scene.frame_start, "key_fps": scene.render.fps / scene.render.fps_base}


def rig_for(context, job_dir, obj, python=None):
    """The armature to bake job_dir's synthesis onto: obj; for a bundled synthesizer, obj when
    it has the synthesizer's skeleton, else its rig (imported into the scene when missing)."""
    if bundled.is_bundled(job_dir):
        return bundled.ensure_rig(context, job_dir, obj, python)[0]
    return obj


def check_skeleton(obj, result):
    missing = [b for b in result["body_names"] if b not in obj.data.bones]
    if missing:
        raise ValueError(f"'{obj.name}' is not the skeleton the synthesizer learned (no bones {', '.join(missing[:4])}"
                         f"{'...' if len(missing) > 4 else ''}): import one of its motion files and bake onto that")


def bake_synthesis(context, job_dir, obj, seconds=10.0, seed=0, target="COPY", arrows=True,
                   newtons_per_metre=bake.DEFAULT_N_PER_M, python=None):
    """Synthesize `seconds` of new motion (seed) and bake it; returns (object, action, arrows, figures)."""
    python = prefs.training_python(context, python)
    obj = rig_for(context, job_dir, obj, python)
    if obj is None or obj.type != "ARMATURE":
        raise RuntimeError("select the armature to bake onto")
    out, figures = synth_jobs.synthesize(python, job_dir, seconds, seed, out_dir=bundled.results_dir(context, job_dir))
    dest, action, coll = bake_synthesized(context, job_dir, obj, out, seed, target, arrows, newtons_per_metre)
    figures["out"] = out
    return dest, action, coll, figures


def bake_synthesized(context, job_dir, obj, out, seed, target="COPY", arrows=True,
                     newtons_per_metre=bake.DEFAULT_N_PER_M):
    """Bake the synthesis result file `out` (of seed) onto obj; returns (object, action, arrows)."""
    if obj is None or obj.type != "ARMATURE":
        raise RuntimeError("select the armature to bake onto")
    result = bake.load_result(job_dir, path=out)
    check_skeleton(obj, result)
    name = f"{os.path.basename(os.path.normpath(job_dir))}_seed{int(seed)}"
    dest, action, coll = bake.bake_job(context, synth_jobs.control_dir(job_dir), obj=obj, target=target, arrows=arrows,
                                       newtons_per_metre=newtons_per_metre, result=result, name=name,
                                       meta=synth_meta(context), with_mannequin=True)
    dest[SEED_PROP] = int(seed)
    action[SEED_PROP] = int(seed)
    return dest, action, coll


class SynthBake:
    """Bake Synthesis one `step()` at a time (the modal operator's timer; `run()` blocks): the
    synthesis in a worker process, then the bake, so Blender stays responsive meanwhile."""

    def __init__(self, context, job_dir, obj, seconds=10.0, seed=0, target="COPY", arrows=True,
                 newtons_per_metre=bake.DEFAULT_N_PER_M, python=None):
        python = prefs.training_python(context, python)
        obj = rig_for(context, job_dir, obj, python)
        if obj is None or obj.type != "ARMATURE":
            raise RuntimeError("select the armature to bake onto")
        self.context, self.job_dir, self.obj, self.seconds, self.seed = context, job_dir, obj, float(seconds), int(seed)
        self.target, self.arrows, self.newtons_per_metre = target, arrows, newtons_per_metre
        self.pool = synth_jobs.SynthPool(python, job_dir, [(self.seed, self.seconds)], workers=1,
                                         out_dir=bundled.results_dir(context, job_dir))
        self.result = None  # (object, action, arrows) once baked
        self.errors = []
        self.t0 = time.perf_counter()

    @property
    def fraction(self):
        if self.pool.complete:
            return 1.0
        return min(0.95, (time.perf_counter() - self.t0) / (2.0 + self.seconds / 6.0))

    def status_text(self):
        return f"RFC: synthesizing {self.seconds:g} s (seed {self.seed})..."

    def step(self):
        for task in self.pool.poll():
            if task["error"]:
                raise RuntimeError(f"synthesis failed: {task['error']}")
            self.figures = task["figures"]
            self.result = bake_synthesized(self.context, self.job_dir, self.obj, task["out"], self.seed, self.target,
                                           self.arrows, self.newtons_per_metre)
        return self.pool.complete

    def cancel(self):
        self.pool.cancel()

    def run(self, poll_s=0.1):
        while not self.step():
            time.sleep(poll_s)
        return self


# ---------------------------------------------------------------------------- crowds

def rig_meshes(rig):
    """The meshes that belong to a rig: its mesh children (mannequin shapes, skinned meshes)."""
    return [c for c in rig.children if c.type == "MESH"]


def duplicate_rig(rig, collection, name):
    """A new character: the armature object copied (sharing its armature data, no animation) and
    each of its meshes as a linked duplicate (sharing the mesh data), all in `collection`."""
    arm = rig.copy()
    arm.animation_data_clear()
    arm.name = name
    collection.objects.link(arm)
    for child in rig_meshes(rig):
        c = child.copy()  # an object copy shares its data: a linked duplicate
        c.animation_data_clear()
        c.parent = arm
        c.parent_type, c.parent_bone = child.parent_type, child.parent_bone
        c.matrix_parent_inverse = child.matrix_parent_inverse.copy()
        c.matrix_basis = child.matrix_basis.copy()
        for mod in c.modifiers:
            if mod.type == "ARMATURE" and mod.object == rig:
                mod.object = arm
        if child.get(mannequin.TAG) == rig.name:
            c[mannequin.TAG] = arm.name
        c.name = child.name.replace(rig.name, name, 1) if rig.name in child.name else f"{name}_{child.name}"
        collection.objects.link(c)
    return arm


def remove_character(arm):
    """Remove an armature object, its children, its action and (when no one else uses them) their
    data: what duplicate_rig / bake_job / import_rig made of one character."""
    action = arm.animation_data.action if arm.animation_data else None
    for obj in [c for c in arm.children_recursive] + [arm]:
        data = obj.data
        bpy.data.objects.remove(obj)
        if data is not None and data.users == 0:
            if isinstance(data, bpy.types.Mesh):
                bpy.data.meshes.remove(data)
            elif isinstance(data, bpy.types.Armature):
                bpy.data.armatures.remove(data)
    if action is not None and action.users == 0:
        bpy.data.actions.remove(action)


def crowd_layout(count, layout="grid", spacing=2.0, area=(10.0, 10.0), facing="random", seed=0):
    """(positions (K, 2), facings (K,) radians) of a crowd."""
    if count < 1:
        raise ValueError("a crowd needs at least one character")
    if spacing <= 0:
        raise ValueError("the spacing must be positive")
    if layout == "grid":
        pos = crowd_math.grid_positions(count, spacing)
    elif layout == "scatter":
        pos = crowd_math.scatter_positions(count, spacing, area, seed=seed)
    else:
        raise ValueError(f"unknown layout {layout!r} (grid or scatter)")
    return pos, crowd_math.facings(count, facing, seed=seed)


class CrowdBake:
    """Synthesize and bake a crowd, one `step()` at a time (the modal operator's timer, or `run()`).

    K characters from `rig`, seeds seed*1000 + k; synthesis in at most `workers` processes at
    once; each finished result is baked at once in this (Blender's) process.
    """

    def __init__(self, context, job_dir, rig, count, seconds, layout="grid", spacing=2.0, area=(10.0, 10.0),
                 facing="random", seed=0, workers=None, python=None, arrows=False,
                 newtons_per_metre=bake.DEFAULT_N_PER_M, ray_address=None, on_failure="bake-others"):
        if seconds <= 0:
            raise ValueError("the length must be positive")
        on_failure = str(on_failure).lower().replace("_", "-")
        if on_failure not in ON_FAILURE:
            raise ValueError(f"unknown on_failure {on_failure!r} ({' or '.join(ON_FAILURE)})")
        self.on_failure = on_failure
        python = prefs.training_python(context, python)
        self.imported_rig = None  # a bundled synthesizer's rig imported for this crowd
        if bundled.is_bundled(job_dir):
            rig, imported = bundled.ensure_rig(context, job_dir, rig, python)
            self.imported_rig = rig if imported else None
        if rig is None or rig.type != "ARMATURE":
            raise RuntimeError("select the rig (an armature) to make the crowd of")
        self.context, self.rig, self.job_dir = context, rig, os.path.abspath(job_dir)
        self.count, self.seconds, self.arrows, self.newtons_per_metre = int(count), float(seconds), arrows, newtons_per_metre
        self.positions, self.facings = crowd_layout(self.count, layout, spacing, area, facing, seed)
        cursor = context.scene.cursor.location
        self.positions = self.positions + np.array([cursor.x, cursor.y])
        self.seeds = [int(seed) * 1000 + k for k in range(self.count)]
        self.workers = max(1, min(self.count, int(workers or prefs.get(context).threads)))
        self.ray_address = (prefs.get(context).ray_address if ray_address is None else ray_address) or None
        self.pool = synth_jobs.SynthPool(python, self.job_dir, [(s, self.seconds) for s in self.seeds],
                                         workers=self.workers, tag=f"crowd{int(seed)}", ray_address=self.ray_address,
                                         out_dir=bundled.results_dir(context, job_dir))
        self.collection = bpy.data.collections.new(f"RFC Crowd {rig.name}")
        context.scene.collection.children.link(self.collection)
        self.collection[CROWD_TAG] = self.job_dir
        self.characters = [None] * self.count
        self.errors = []
        self.failed = []  # (index, seed, error) of each character that failed
        self.pending = []  # bake-none: the results held until every character is in
        self.discarded = False  # bake-none and a failure: nothing was added to the scene
        self.synth_wall_s = 0.0
        self.bake_s = 0.0
        self._clock = time.perf_counter
        self.t0 = self._clock()

    @property
    def baked(self):
        return sum(c is not None for c in self.characters)

    @property
    def fraction(self):
        """Synthesis counts for 3/4 of the work, baking for 1/4; a running synthesis by its expected
        time (about 2 s to start and 6x real time on one core)."""
        expected = 2.0 + self.seconds / 6.0
        synth = len(self.pool.finished) + sum(
            min(0.95, (self._clock() - t) / expected) for t in self.pool.running)
        return min(1.0, (0.75 * synth + 0.25 * self.baked) / self.count)

    def status_text(self):
        where = f"on Ray {self.ray_address}" if self.ray_address else f"{len(self.pool.running)} running"
        return f"RFC crowd: synthesized {len(self.pool.finished)}/{self.count} ({where}), baked {self.baked}/{self.count}"

    def step(self):
        """Start/reap synthesis workers and bake what finished; True when the crowd is complete."""
        if self.discarded:
            return True
        for task in self.pool.poll():
            self.synth_wall_s += task.get("wall_s", 0.0)
            if task["error"]:
                self._fail(task, task["error"])
            elif self.on_failure == "bake-none":
                self.pending.append(task)
            else:
                self._bake_one(task)
        if self.pool.complete and self.on_failure == "bake-none":
            if self.failed:
                self.discard()
            else:
                for task in self.pending:
                    self._bake_one(task)
                    if self.failed:  # a bake that failed: still nothing in the scene
                        self.discard()
                        break
                self.pending = []
        return self.pool.complete

    def _fail(self, task, error):
        self.failed.append((task["index"], task["seed"], str(error)))
        self.errors.append(f"character {task['index']} (seed {task['seed']}): {error}")

    def _bake_one(self, task):
        t = self._clock()
        try:
            self.characters[task["index"]] = self._bake(task)
        except (RuntimeError, ValueError, OSError, KeyError) as err:  # e.g. an unreadable result file
            self._fail(task, f"{type(err).__name__}: {err}")
        self.bake_s += self._clock() - t

    def failure_line(self):
        """One line: which characters failed and what was baked ("" when none failed)."""
        if not self.failed:
            return ""
        which = "; ".join(f"character {k} (seed {seed}): {err}" for k, seed, err in sorted(self.failed))
        what = ("nothing was baked (On Failure: Bake None)" if self.discarded
                else f"baked the other {self.baked} of {self.count}")
        return " ".join(f"{len(self.failed)} of {self.count} character(s) failed: {which}; {what}".split())

    def discard(self):
        """Bake none: remove what this crowd added to the scene (its characters, their actions and
        arrows, its collection, a rig imported for it)."""
        self.pool.cancel()
        for k, arm in enumerate(self.characters):
            if arm is not None:
                remove_character(arm)
                self.characters[k] = None
        for coll in list(self.collection.children_recursive):
            for obj in list(coll.objects):
                bpy.data.objects.remove(obj)
            bpy.data.collections.remove(coll)
        for obj in list(self.collection.objects):
            bpy.data.objects.remove(obj)
        bpy.data.collections.remove(self.collection)
        if self.imported_rig is not None:
            remove_character(self.imported_rig)
            self.imported_rig = None
        self.discarded = True

    def _bake(self, task):
        k = task["index"]
        result = bake.load_result(self.job_dir, path=task["out"])
        check_skeleton(self.rig, result)
        (x, y), phi = self.positions[k], float(self.facings[k])
        name = f"{self.rig.name}_crowd_{k:03d}"
        arm = duplicate_rig(self.rig, self.collection, name)
        try:
            return self._bake_onto(arm, task, result, name, x, y, phi)
        except Exception:
            remove_character(arm)  # no half-made character in the scene
            raise

    def _bake_onto(self, arm, task, result, name, x, y, phi):
        scale = tuple(self.rig.matrix_world.to_scale())
        arm.matrix_world = crowd_math.placement_matrix(x, y, phi, scale=scale).T.tolist()
        placed = crowd_math.place_result(result, x, y, phi)
        dest, action, coll = bake.bake_job(self.context, synth_jobs.control_dir(self.job_dir), obj=arm, target="SELF",
                                           arrows=self.arrows, newtons_per_metre=self.newtons_per_metre, result=placed,
                                           name=f"{name}_seed{task['seed']}", meta=synth_meta(self.context),
                                           with_mannequin=False)
        if coll is not None:
            self.context.scene.collection.children.unlink(coll)
            self.collection.children.link(coll)
        for o in [arm] + list(arm.children):
            o[CROWD_TAG] = self.job_dir
        arm[SEED_PROP] = task["seed"]
        action[SEED_PROP] = task["seed"]
        return arm

    def cancel(self):
        self.pool.cancel()

    def run(self, on_progress=None, poll_s=0.1):
        """Block until complete (background mode, batch); on_progress(self) after each change."""
        last = None
        while True:
            done = self.step()
            now = (len(self.pool.finished), self.baked)
            if on_progress and now != last:
                on_progress(self)
                last = now
            if done:
                return self
            time.sleep(poll_s)

    def summary(self):
        """The crowd's figures: characters, seconds, wall time, per-character synthesis speed."""
        wall = self._clock() - self.t0
        per = [t["figures"].get("realtime_factor") for t in self.pool.finished if t.get("figures")]
        return {"characters": self.baked, "seconds": self.seconds, "wall_s": round(wall, 2),
                "synthesis_s": round(self.synth_wall_s, 2), "bake_s": round(self.bake_s, 2), "workers": self.workers,
                "ray_address": self.ray_address,
                "mean_realtime_factor": round(float(np.mean(per)), 1) if per else None,
                "crowd_realtime_factor": round(self.baked * self.seconds / wall, 1) if wall > 0 else None,
                "errors": self.errors, "failed": [k for k, _, _ in sorted(self.failed)],
                "on_failure": self.on_failure, "collection": None if self.discarded else self.collection.name}
