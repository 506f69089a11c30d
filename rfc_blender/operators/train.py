"""Train RFC, Cancel, Resume, Bake Physics and the jobs list: thin operators over training/bake."""
import json
import os

import bpy
from bpy.props import BoolProperty, IntProperty, StringProperty

from .. import bake, jobs, prefs, training
from ..engine import MocapFormatError


def _job(job_dir):
    info = training.JOBS.get(os.path.abspath(job_dir)) if job_dir else None
    if info is None and job_dir and os.path.isdir(job_dir):
        info = training.JOBS.setdefault(os.path.abspath(job_dir), jobs.open_job(job_dir))
    return info


class RFC_OT_train(bpy.types.Operator):
    """Export the armature's motion into a new job and train an RFC policy on it in a separate process"""

    bl_idname = "rfc.train"
    bl_label = "Train RFC"

    iterations: IntProperty(default=0, min=0, max=10**9, options={"HIDDEN", "SKIP_SAVE"},
                            description="Budget in PPO iterations instead of minutes (tests, batch)")
    overrides: StringProperty(default="", options={"HIDDEN", "SKIP_SAVE"},
                              description="JSON of job-config settings merged on top (tests, batch)")
    wait: BoolProperty(default=False, options={"HIDDEN", "SKIP_SAVE"},
                       description="Block until the job ends, printing progress (background mode)")

    @classmethod
    def poll(cls, context):
        s = context.scene.rfc
        obj = s.armature or context.object
        return obj is not None and obj.type == "ARMATURE"

    def execute(self, context):
        s = context.scene.rfc
        obj = s.armature or context.object
        kwargs = dict(action=s.action, mode=s.mode, preset=s.preset, minutes=s.minutes,
                      motion=s.motion_kind if s.mode == "implicit" else "general",
                      explicit_bodies=[b.strip() for b in s.explicit_bodies.split(",") if b.strip()],
                      iterations=self.iterations or None,
                      overrides=json.loads(self.overrides) if self.overrides else None)
        if s.use_custom_range:
            kwargs.update(frame_start=s.frame_start, frame_end=s.frame_end)
        kwargs["from_file"] = s.motion_source == "FILE"
        try:
            info = training.start(context, obj, **kwargs)
        except (RuntimeError, ValueError, MocapFormatError, OSError) as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        s.active_job = info.job_dir
        self.report({"INFO"}, f"Training {info.name} started (pid {info.pid}); follow it in the RFC tab")
        if self.wait:
            jobs.wait(info, on_progress=lambda i, r: print(jobs.progress_line(i, r), flush=True),
                      on_eval=lambda i, r: print(jobs.eval_line(i, r), flush=True))
            self.report({"INFO"} if info.state == jobs.DONE else {"WARNING"}, f"{info.name}: {info.summary_line()}")
        return {"FINISHED"}


class _JobOperator:
    job_dir: StringProperty(name="Job", default="", options={"SKIP_SAVE"})

    def info(self, context):
        return _job(self.job_dir or context.scene.rfc.active_job)


class RFC_OT_cancel_job(_JobOperator, bpy.types.Operator):
    """Stop the training worker (it saves a checkpoint: Resume continues from it)"""

    bl_idname = "rfc.cancel_job"
    bl_label = "Cancel Training"

    def execute(self, context):
        info = self.info(context)
        if info is None or not training.cancel(info):
            self.report({"WARNING"}, "that job is not running")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Cancelling {info.name} (saving a checkpoint)")
        return {"FINISHED"}


class RFC_OT_watch_job(_JobOperator, bpy.types.Operator):
    """Follow the job in the status bar until it ends; Esc cancels the training (it checkpoints)"""

    bl_idname = "rfc.watch_job"
    bl_label = "Watch (Esc Cancels)"

    _timer = None

    def invoke(self, context, _event):
        info = self.info(context)
        if info is None or info.state in jobs.FINAL:
            self.report({"WARNING"}, "that job is not running")
            return {"CANCELLED"}
        self.job_dir = info.job_dir
        self._timer = context.window_manager.event_timer_add(training.POLL_S, window=context.window)
        context.window_manager.modal_handler_add(self)
        self.report({"INFO"}, f"Watching {info.name}: Esc cancels it")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        info = self.info(context)
        if event.type == "ESC" and event.value == "PRESS":
            training.cancel(info)
            self.report({"WARNING"}, f"Cancelling {info.name} (saving a checkpoint)")
            return self._finish(context)
        if event.type == "TIMER" and (info is None or info.state in jobs.FINAL):
            return self._finish(context)
        return {"PASS_THROUGH"}

    def _finish(self, context):
        context.window_manager.event_timer_remove(self._timer)
        return {"FINISHED"}


class RFC_OT_resume_job(_JobOperator, bpy.types.Operator):
    """Continue a cancelled or failed job from its last checkpoint"""

    bl_idname = "rfc.resume_job"
    bl_label = "Resume Training"

    def execute(self, context):
        info = self.info(context)
        if info is None or not info.can_resume:
            self.report({"WARNING"}, "that job has no checkpoint to resume from")
            return {"CANCELLED"}
        try:
            training.resume(context, info)
        except (RuntimeError, OSError) as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Resuming {info.name}")
        return {"FINISHED"}


class RFC_OT_select_job(_JobOperator, bpy.types.Operator):
    """Show this job's progress and learning curve"""

    bl_idname = "rfc.select_job"
    bl_label = "Select Job"

    def execute(self, context):
        context.scene.rfc.active_job = self.job_dir
        return {"FINISHED"}


class RFC_OT_refresh_jobs(bpy.types.Operator):
    """Look for jobs in the jobs folder again"""

    bl_idname = "rfc.refresh_jobs"
    bl_label = "Refresh Jobs"

    def execute(self, context):
        found = training.scan(context)
        for info in found:
            info.refresh()
        self.report({"INFO"}, f"{len(found)} job(s) in {prefs.jobs_root(context)}")
        return {"FINISHED"}


class RFC_OT_show_curve(_JobOperator, bpy.types.Operator):
    """Open the job's learning curve (imitation return against samples) as an image"""

    bl_idname = "rfc.show_curve"
    bl_label = "Show Learning Curve"

    def execute(self, context):
        info = self.info(context)
        if info is None:
            return {"CANCELLED"}
        img = training.curve_image(info)
        for area in context.screen.areas if context.screen else []:
            if area.type == "IMAGE_EDITOR":
                area.spaces.active.image = img
                break
        self.report({"INFO"}, f"Image '{img.name}' (open it in an Image Editor)")
        return {"FINISHED"}


class RFC_OT_bake(_JobOperator, bpy.types.Operator):
    """Bake the motion simulated by the job's best policy so far (also while it trains) as a new action, with force arrows"""

    bl_idname = "rfc.bake"
    bl_label = "Bake Physics"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        s = context.scene.rfc
        info = self.info(context)
        if info is None:
            self.report({"ERROR"}, "no job selected")
            return {"CANCELLED"}
        meta = info.meta
        obj = bpy.data.objects.get(meta.get("armature", "")) or s.armature or context.object
        python = prefs.interpreter(context)[0] if jobs.result_is_stale(info.job_dir) else None
        try:
            dest, action, coll = bake.bake_job(context, info.job_dir, obj=obj, target=s.bake_target,
                                               arrows=s.bake_arrows, newtons_per_metre=s.newtons_per_metre,
                                               python=python)
        except (RuntimeError, ValueError, OSError, KeyError) as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        if coll is not None:
            bake.show_forces(s.show_forces)
        metrics = bake.job_metrics(info.job_dir) or {}
        extra = f", MPJPE {metrics['mpjpe_mm']:.0f} mm" if "mpjpe_mm" in metrics else ""
        if metrics.get("policy"):  # evaluate says which policy it played: the best so far, or the last
            extra += f", the {metrics['policy']} policy" + (
                f" of iteration {metrics['policy_iteration']}" if metrics.get("policy_iteration") is not None else "")
        self.report({"INFO"}, f"Baked {info.name} onto {dest.name} ({action.name}){extra}")
        return {"FINISHED"}


CLASSES = (RFC_OT_train, RFC_OT_cancel_job, RFC_OT_watch_job, RFC_OT_resume_job, RFC_OT_select_job, RFC_OT_refresh_jobs,
           RFC_OT_show_curve, RFC_OT_bake)
