"""Open a .blend the batch saved and report what is in it.

usage: python check_saved.py FILE.blend
"""
import sys

import common


def main(path):
    import bpy

    bpy.ops.wm.open_mainfile(filepath=path)
    common.result(
        objects=sorted(o.name for o in bpy.data.objects if o.type in ("ARMATURE", "EMPTY") or "rfc_force" in o),
        actions=sorted(a.name for a in bpy.data.actions),
        baked=[o.name for o in bpy.data.objects if "rfc_job" in o],
        force_collections=[c.name for c in bpy.data.collections if "rfc_forces" in c],
        mannequins=len([o for o in bpy.data.objects if "rfc_mannequin" in o]),
        arrows=len([o for o in bpy.data.objects if "rfc_force" in o]))


if __name__ == "__main__":
    common.run(main)
