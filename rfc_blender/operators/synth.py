"""Train Motion Synthesizer, Bake Synthesis, Bake Crowd: thin operators over synthesis.py."""
import json
import os

import bpy
from bpy.props import BoolProperty, IntProperty, StringProperty

from .. import bundled, jobs, synthesis, training
from ..engine import MocapFormatError
from .train import _JobOperator


def _rig(context, info=None):
    """The armature to bake onto: the panel's, else the active object, else the job's."""
    s = context.scene.rfc
    obj = s.armature or context.object
    if (obj is None or obj.type != "ARMATURE") and info is not None:
        obj = bpy.data.objects.get(info.meta.get("armature", ""))
    return obj if obj is not None and obj.type == "ARMATURE" else None


class RFC_OT_synth_add_action(bpy.types.Operator):
    """Add an action to the clips the motion synthesizer learns from"""

    bl_idname = "rfc.synth_add_action"
    bl_label = "Add Action"

    every: BoolProperty(name="All Actions", default=False, options={"SKIP_SAVE"},
                        description="Add every action of the file not listed yet (not baked results or arrows)")

    def execute(self, context):
        s = context.scene.rfc
        listed = {item.action for item in s.synth_actions if item.action is not None}
        if self.every:
            for action in bpy.data.actions:
                baked = "rfc_job" in action or action.name.startswith("RFC_Force")  # results, force arrows
                if action not in listed and not baked:
                    s.synth_actions.add().action = action
        else:
            obj = s.armature or context.object
            current = obj.animation_data.action if obj is not None and obj.animation_data else None
            s.synth_actions.add().action = current if current not in listed else None
        return {"FINISHED"}


class RFC_OT_synth_remove_action(bpy.types.Operator):
    """Remove this action from the training clips"""

    bl_idname = "rfc.synth_remove_action"
    bl_label = "Remove Action"

    index: IntProperty(default=0, min=0, max=1000000, options={"SKIP_SAVE"})

    def execute(self, context):
        s = context.scene.rfc
        if 0 <= self.index < len(s.synth_actions):
            s.synth_actions.remove(self.index)
        return {"FINISHED"}


class RFC_OT_train_synth(bpy.types.Operator):
    """Train a motion synthesizer (the paper's dual policy: a kinematic CVAE, then an RFC control policy tracking
    its forecasts) on the listed actions or a folder of files, in a separate process"""

    bl_idname = "rfc.train_synth"
    bl_label = "Train Motion Synthesizer"

    iterations: IntProperty(default=0, min=0, max=10**9, options={"HIDDEN", "SKIP_SAVE"},
                            description="Budget in iterations per stage instead of minutes (tests, batch)")
    overrides: StringProperty(default="", options={"HIDDEN", "SKIP_SAVE"},
                              description="JSON {kinematic: {...}, control: {...}} merged into the job (tests)")

    def execute(self, context):
        s = context.scene.rfc
        kwargs = dict(minutes=s.synth_minutes, iterations=self.iterations or None, seed=s.synth_seed, mode=s.mode,
                      overrides=json.loads(self.overrides) if self.overrides else None)
        try:
            if s.synth_source == "FOLDER":
                clips, asf = synthesis.folder_clips(s.synth_folder)
                info = synthesis.start_training(context, clips=clips, asf=asf,
                                                name=os.path.basename(os.path.normpath(s.synth_folder)), **kwargs)
            else:
                obj = s.armature or context.object
                actions = [item.action for item in s.synth_actions if item.action is not None]
                info = synthesis.start_training(context, obj=obj, actions=actions, **kwargs)
        except (RuntimeError, ValueError, MocapFormatError, OSError) as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        s.active_job = info.job_dir
        self.report({"INFO"}, f"Training motion synthesizer {info.name} (pid {info.pid}); follow it in the RFC tab")
        return {"FINISHED"}


class _WorkModal:
    """Run a synthesis.SynthBake / CrowdBake: blocking in execute() (background mode, scripts),
    step by step on a timer in invoke() (the UI stays responsive; progress in the status bar
    and the panel; Esc stops it)."""

    _work = None
    _timer = None

    def make(self, context):
        raise NotImplementedError

    def done(self, context, work):
        raise NotImplementedError

    def execute(self, context):
        try:
            work = self.make(context).run()
        except (RuntimeError, ValueError, OSError, KeyError) as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        return self.done(context, work)

    def invoke(self, context, _event):
        if context.window is None:
            return self.execute(context)
        try:
            self._work = self.make(context)
        except (RuntimeError, ValueError, OSError, KeyError) as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.25, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, 100)
        self.report({"INFO"}, f"{self._work.status_text()} Esc stops")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        work = self._work
        if event.type == "ESC" and event.value == "PRESS":
            work.cancel()
            self._end(context)
            self.report({"WARNING"}, f"Stopped: {work.status_text()}")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            finished = work.step()
        except (RuntimeError, ValueError, OSError, KeyError) as err:
            work.cancel()
            self._end(context)
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        context.window_manager.progress_update(int(100 * work.fraction))
        context.scene.rfc.synth_progress = f"{work.status_text()} ({100 * work.fraction:.0f}%)"
        if context.workspace:
            context.workspace.status_text_set(context.scene.rfc.synth_progress)
        for area in context.screen.areas if context.screen else []:
            if area.type == "VIEW_3D":
                area.tag_redraw()
        if not finished:
            return {"RUNNING_MODAL"}
        self._end(context)
        return self.done(context, work)

    def _end(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        context.scene.rfc.synth_progress = ""
        if context.workspace:
            context.workspace.status_text_set(None)


def _synthesizer(op, context):
    """(job folder, armature) a bake operator works on: a bundled synthesizer (its rig is
    found or imported by synthesis.rig_for) or the selected job."""
    if op.job_dir and bundled.is_bundled(op.job_dir):
        return op.job_dir, _rig(context)
    info = op.info(context)
    if info is None:
        raise RuntimeError("no job selected")
    return info.job_dir, _rig(context, info)


class RFC_OT_bake_synth(_WorkModal, _JobOperator, bpy.types.Operator):
    """Synthesize new motion (Length, Seed) with the trained synthesizer and bake it onto the armature, with
    residual-force arrows"""

    bl_idname = "rfc.bake_synth"
    bl_label = "Bake Synthesis"
    bl_options = {"REGISTER", "UNDO"}

    def make(self, context):
        s = context.scene.rfc
        job_dir, rig = _synthesizer(self, context)
        return synthesis.SynthBake(context, job_dir, rig, seconds=s.synth_seconds,
                                   seed=s.synth_seed, target=s.bake_target, arrows=s.bake_arrows,
                                   newtons_per_metre=s.newtons_per_metre)

    def done(self, context, work):
        s = context.scene.rfc
        dest, action, coll = work.result
        if coll is not None:
            from .. import bake

            bake.show_forces(s.show_forces)
        self.report({"INFO"}, f"Baked {work.seconds:g} s (seed {work.seed}) onto {dest.name} ({action.name}), "
                              f"synthesized at {work.figures.get('realtime_factor')}x real time")
        return {"FINISHED"}


class RFC_OT_bake_crowd(_WorkModal, _JobOperator, bpy.types.Operator):
    """Bake a crowd: Characters copies of the rig (linked duplicates of its meshes), each with its own seed and
    action, placed by Layout; synthesis runs in parallel worker processes. Esc stops it"""

    bl_idname = "rfc.bake_crowd"
    bl_label = "Bake Crowd"
    bl_options = {"REGISTER", "UNDO"}

    def make(self, context):
        s = context.scene.rfc
        job_dir, rig = _synthesizer(self, context)
        facing = "random" if s.crowd_facing == "random" else s.crowd_facing_deg
        return synthesis.CrowdBake(context, job_dir, rig, s.crowd_count, s.synth_seconds,
                                   layout=s.crowd_layout, spacing=s.crowd_spacing, area=tuple(s.crowd_area),
                                   facing=facing, seed=s.synth_seed, arrows=s.crowd_arrows,
                                   newtons_per_metre=s.newtons_per_metre, on_failure=s.crowd_on_failure)

    def done(self, context, crowd):
        fig = crowd.summary()
        if crowd.discarded:
            self.report({"ERROR"}, crowd.failure_line())
            return {"CANCELLED"}
        if crowd.failed:
            self.report({"WARNING"}, crowd.failure_line())
        self.report({"INFO"}, f"Crowd of {fig['characters']} in '{fig['collection']}' ({fig['wall_s']:.0f} s; "
                              f"synthesis {fig['mean_realtime_factor']}x real time per character)")
        return {"FINISHED"}


CLASSES = (RFC_OT_synth_add_action, RFC_OT_synth_remove_action, RFC_OT_train_synth, RFC_OT_bake_synth,
           RFC_OT_bake_crowd)
