"""Thin operators: properties -> keyword arguments -> one call -> report()."""
import bpy

from . import import_mocap, train

CLASSES = import_mocap.CLASSES + train.CLASSES


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
