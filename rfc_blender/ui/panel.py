"""The "RFC" tab of the 3D View sidebar (N panel)."""
import os

import bpy

from .. import plot
from ..armature_build import SOURCE_PROP
from ..operators.import_mocap import RFC_OT_import_amc, RFC_OT_import_bvh


class VIEW3D_PT_rfc_import(bpy.types.Panel):
    """Import motion capture onto a new armature, and show what the active armature plays."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "RFC"
    bl_label = "Motion Capture"

    def draw(self, context):
        layout = self.layout
        col = layout.column(align=True)
        col.operator(RFC_OT_import_bvh.bl_idname, text="Import BVH", icon="IMPORT")
        col.operator(RFC_OT_import_amc.bl_idname, text="Import ASF/AMC", icon="IMPORT")
        obj = context.object
        if obj is None or obj.type != "ARMATURE":
            layout.label(text="Select an armature to train on", icon="INFO")
            return
        box = layout.box()
        box.label(text=obj.name, icon="ARMATURE_DATA")
        box.label(text=f"{len(obj.data.bones)} bones")
        action = obj.animation_data.action if obj.animation_data else None
        if action is not None:
            start, end = action.frame_range
            box.label(text=f"{action.name}: frames {int(start)}-{int(end)}", icon="ACTION")
        source = obj.get(SOURCE_PROP)
        if source:
            box.label(text=os.path.basename(source), icon="FILE")


_STATE_ICONS = {"starting": "TIME", "running": "PLAY", "done": "CHECKMARK", "cancelled": "PAUSE", "failed": "ERROR"}


class VIEW3D_PT_rfc_train(bpy.types.Panel):
    """What to train on and how: armature, action, range, residual forces, quality, budget."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "RFC"
    bl_label = "Train RFC"

    def draw(self, context):
        from ..operators.train import RFC_OT_train

        s = context.scene.rfc
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(s, "armature")
        obj = s.armature or context.object
        if obj is not None and obj.get(SOURCE_PROP):
            layout.prop(s, "motion_source")
        from_file = s.motion_source == "FILE" and obj is not None and obj.get(SOURCE_PROP)
        if not from_file:
            layout.prop(s, "action")
            layout.prop(s, "use_custom_range")
        if s.use_custom_range and not from_file:
            row = layout.row(align=True)
            row.prop(s, "frame_start")
            row.prop(s, "frame_end")
        layout.prop(s, "mode")
        if s.mode == "explicit":
            layout.prop(s, "explicit_bodies")
        if s.mode == "implicit":
            layout.prop(s, "motion_kind")
        layout.prop(s, "preset")
        layout.prop(s, "minutes")
        layout.operator(RFC_OT_train.bl_idname, icon="PLAY")
        _draw_quality(layout, s)


def _draw_quality(layout, s):
    """The selected RFC job's latest evaluated quality and its best so far (from evals.jsonl),
    under Train RFC: what tells a user, while it trains, whether it is good enough to stop."""
    from .. import quality, training

    info = training.JOBS.get(s.active_job)
    if info is None or info.kind != "rfc":
        return
    box = layout.box()
    box.label(text=f"{info.name}: {info.state}", icon=_STATE_ICONS.get(info.state, "QUESTION"))
    col = box.column(align=True)
    for text, icon in quality.readout(info.evals):
        col.label(text=text, icon=icon)


class VIEW3D_PT_rfc_synth(bpy.types.Panel):
    """Train a motion synthesizer (the dual policy) on several clips; bake new motion and crowds in Jobs."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "RFC"
    bl_label = "Motion Synthesizer"

    def draw(self, context):
        s = context.scene.rfc
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(s, "synth_source")
        if s.synth_source == "FOLDER":
            layout.prop(s, "synth_folder")
        else:
            col = layout.column(align=True)
            for k, item in enumerate(s.synth_actions):
                row = col.row(align=True)
                row.prop(item, "action", text="")
                row.operator("rfc.synth_remove_action", text="", icon="X").index = k
            row = col.row(align=True)
            row.operator("rfc.synth_add_action", icon="ADD")
            row.operator("rfc.synth_add_action", text="All", icon="ACTION").every = True
        layout.prop(s, "mode")
        layout.prop(s, "synth_minutes")
        layout.operator("rfc.train_synth", icon="PLAY")
        _draw_bundled(layout, s)


def _draw_bundled(layout, s):
    """The synthesizers that ship with the add-on (rfc_blender/bundled.py): bake at once."""
    from .. import bundled

    for name, folder in bundled.synthesizers().items():
        box = layout.box()
        box.label(text=f"Bundled: {name}", icon="COMMUNITY")
        box.label(text="Trained on CMU locomotion; no training needed" if name == "cmu_locomotion"
                  else "Ships with the add-on; no training needed", icon="INFO")
        _draw_synth_bake(box, s, folder)


def _draw_synth_bake(box, s, info):
    """Bake Synthesis and Bake Crowd of a trained synthesizer job (a JobInfo or a bundled folder)."""
    job_dir = info if isinstance(info, str) else info.job_dir
    col = box.column()
    col.use_property_split = True
    col.prop(s, "synth_seconds")
    col.prop(s, "synth_seed")
    col.prop(s, "bake_target")
    col.prop(s, "bake_arrows")
    col.operator("rfc.bake_synth", icon="REC").job_dir = job_dir
    col.separator()
    col.prop(s, "crowd_count")
    col.prop(s, "crowd_layout")
    col.prop(s, "crowd_spacing")
    if s.crowd_layout == "scatter":
        col.prop(s, "crowd_area")
    col.prop(s, "crowd_facing")
    if s.crowd_facing != "random":
        col.prop(s, "crowd_facing_deg")
    col.prop(s, "crowd_arrows")
    col.prop(s, "crowd_on_failure")
    col.operator("rfc.bake_crowd", icon="COMMUNITY").job_dir = job_dir
    if s.synth_progress:
        col.label(text=s.synth_progress, icon="TIME")


class VIEW3D_PT_rfc_jobs(bpy.types.Panel):
    """Training jobs: progress, ETA, learning curve, cancel/resume, bake."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "RFC"
    bl_label = "Jobs"

    def draw(self, context):
        from .. import training

        s = context.scene.rfc
        layout = self.layout
        row = layout.row()
        row.label(text=f"{len(training.JOBS)} job(s)")
        row.operator("rfc.refresh_jobs", text="", icon="FILE_REFRESH")
        for info in training.sorted_jobs()[:12]:
            active = info.job_dir == s.active_job
            box = layout.box()
            row = box.row()
            op = row.operator("rfc.select_job", text=info.name, icon=_STATE_ICONS.get(info.state, "QUESTION"),
                              emboss=active)
            op.job_dir = info.job_dir
            if info.state in ("running", "starting"):
                row.operator("rfc.watch_job", text="", icon="HIDE_OFF").job_dir = info.job_dir
                row.operator("rfc.cancel_job", text="", icon="CANCEL").job_dir = info.job_dir
            if info.can_resume:
                row.operator("rfc.resume_job", text="", icon="PLAY").job_dir = info.job_dir
            text = info.summary_line()
            if hasattr(box, "progress"):
                box.progress(factor=info.fraction, type="BAR", text=text)
            else:
                box.label(text=f"{100 * info.fraction:.0f}% {text}")
            if info.state == "failed" and info.message:
                col = box.column(align=True)
                col.alert = True
                for k in range(0, min(len(info.message), 360), 60):
                    col.label(text=info.message[k:k + 60], icon="ERROR" if k == 0 else "BLANK1")
            if not active:
                continue
            icon = training.curve_icon(info)
            if icon:  # a UI unit is 20 px at resolution scale 1: the curve's pixels drawn 1:1
                box.template_icon(icon_value=icon, scale=plot.PANEL_SIZE[0] / 20)
            box.operator("rfc.show_curve", icon="IMAGE_DATA").job_dir = info.job_dir
            if info.kind == "synth":
                if info.has_policy:
                    _draw_synth_bake(box, s, info)
            elif info.can_bake:
                col = box.column()
                col.use_property_split = True
                col.prop(s, "bake_target")
                col.prop(s, "bake_arrows")
                col.prop(s, "newtons_per_metre")
                best = info.best_eval
                text = f"Bake Physics (best: {best['mpjpe_mm']:.0f} mm)" if best.get("mpjpe_mm") is not None else None
                col.operator("rfc.bake", icon="REC", text=text or "Bake Physics").job_dir = info.job_dir
        layout.prop(s, "show_forces", icon="FORCE_FORCE")


CLASSES = (VIEW3D_PT_rfc_import, VIEW3D_PT_rfc_train, VIEW3D_PT_rfc_synth, VIEW3D_PT_rfc_jobs)


register, unregister = bpy.utils.register_classes_factory(CLASSES)
