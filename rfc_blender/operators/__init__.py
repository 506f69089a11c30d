"""Thin operators: properties -> keyword arguments -> one call -> report()."""
import bpy

from . import import_mocap

CLASSES = import_mocap.CLASSES


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
