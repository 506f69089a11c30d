"""RFC for Blender: the extension's root package.

Blender imports this file when the extension is enabled (as `bl_ext.<repo>.rfc_blender`).
Everything that touches `bpy` lives in `rfc_blender/`; the engine it drives is `core/`,
shipped beside it and imported relatively.
"""
from .rfc_blender import register, unregister

__all__ = ["register", "unregister"]
