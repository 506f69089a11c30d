"""Menus and panels: File > Import entries and the 3D View sidebar tab "RFC"."""
from . import menus, panel

_MODULES = (menus, panel)


def register():
    for module in _MODULES:
        module.register()


def unregister():
    for module in reversed(_MODULES):
        module.unregister()
