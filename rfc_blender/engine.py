"""The one place where the add-on imports the engine (`core`).

Installed as an extension, `core` is a sibling package inside the extension
(`bl_ext.<repo>.rfc_blender.core`) and is imported relatively. In the source tree
(tests, the bpy module in plain Python) `rfc_blender` and `core` are both top-level
packages, so the absolute name is used. Only the package layout decides which; an
unrelated top-level `core` is never picked up inside an installed extension.
"""
if "." in __package__:  # bl_ext.<repo>.rfc_blender.rfc_blender
    from ..core import mocap, rotations
    from ..core.errors import MocapFormatError
else:  # source tree: rfc_blender is top level, core beside it
    from core import mocap, rotations
    from core.errors import MocapFormatError

__all__ = ["mocap", "rotations", "MocapFormatError"]
