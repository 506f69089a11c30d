"""The Blender side of RFC: operators, UI and the armature <-> core conversion.

Nothing outside this package imports `bpy`. The bpy-using submodules are imported in
`register()`, so the pure helpers (`rig_math`) can be imported and unit-tested without
Blender.
"""
import importlib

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
