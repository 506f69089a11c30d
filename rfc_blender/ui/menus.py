"""File > Import > Motion Capture for RFC (.bvh) / (.asf/.amc)."""
import bpy

from ..operators.import_mocap import RFC_OT_import_amc, RFC_OT_import_bvh


def draw_import(self, context):
    """Entries appended to File > Import."""
    self.layout.operator(RFC_OT_import_bvh.bl_idname, text="Motion Capture for RFC (.bvh)")
    self.layout.operator(RFC_OT_import_amc.bl_idname, text="Motion Capture for RFC (.asf/.amc)")


def register():
    bpy.types.TOPBAR_MT_file_import.append(draw_import)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(draw_import)
