"""The "RFC" tab of the 3D View sidebar (N panel)."""
import os

import bpy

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


CLASSES = (VIEW3D_PT_rfc_import,)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
