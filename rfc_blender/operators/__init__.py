"""Thin operators: properties -> keyword arguments -> one call -> report()."""
import bpy

from . import import_mocap, synth, train

CLASSES = import_mocap.CLASSES + train.CLASSES + synth.CLASSES


register, unregister = bpy.utils.register_classes_factory(CLASSES)
