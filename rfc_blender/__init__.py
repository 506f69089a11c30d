"""The Blender side of RFC: operators, UI and the armature <-> core conversion.

Nothing outside this package imports `bpy`. The bpy-using submodules are imported in
`register()`, so the pure helpers (`rig_math`) can be imported and unit-tested without
Blender.
"""
import importlib

TESTED_BLENDER = ("4.2", "4.5", "5.0", "5.3")
"""Blender versions the add-on is tested on, as the bpy modules 4.2.23, 4.5.15, 5.0.1 and 5.3.1
(`make test` runs 5.0.1 and 5.3.1, `make test-compat` all four; Makefile BPY_VERSION_*)."""

# bpy-using submodules, registered in this order and unregistered in reverse.
_MODULES = ("props", "prefs", "operators", "ui", "training")


def _modules():
    return [importlib.import_module(f".{name}", __name__) for name in _MODULES]


def register():
    """Register every operator, menu entry and panel of the add-on."""
    for module in _modules():
        module.register()


def unregister():
    """Undo `register()`."""
    for module in reversed(_modules()):
        module.unregister()
