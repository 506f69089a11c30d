"""Install the built extension zip into Blender, enable it and import a clip with it.

usage: python check_install.py ZIP BVH   (BLENDER_USER_RESOURCES must point at a scratch folder)
Checks that the operator and the engine it runs come from the installed copy, not the
source tree, and that disabling the extension removes the operators again.
"""
import os
import sys

import common


def main(zip_path, bvh):
    import bpy
    import addon_utils  # importable once bpy is

    user = os.environ["BLENDER_USER_RESOURCES"]
    assert str(common.ROOT) not in sys.path
    ret = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    assert ret == {"FINISHED"}, ret
    module = "bl_ext.user_default.rfc_blender"
    enabled = addon_utils.check(module)[1]
    package = sys.modules[module]
    op_module = sys.modules[bpy.types.RFC_OT_import_bvh.__module__]
    before = common.scene_counts()
    ret = bpy.ops.rfc.import_bvh(filepath=bvh)
    obj = bpy.context.object
    added = {k: v - common.scene_counts()[k] for k, v in before.items()}
    engine = sys.modules[module + ".rfc_blender.engine"]
    out = dict(
        enabled=enabled, ret=sorted(ret), package_file=package.__file__, op_module=op_module.__name__,
        op_file=op_module.__file__, core_file=engine.mocap.__file__, user=user,
        top_level_core="core" in sys.modules, armature=obj.type, bones=len(obj.data.bones),
        added={k: -v for k, v in added.items()}, import_menu=hasattr(bpy.types, "VIEW3D_PT_rfc_import"),
        mannequin=len([o for o in obj.children if o.get("rfc_mannequin") == obj.name]))
    bpy.ops.preferences.addon_disable(module=module)
    out["disabled_removes_operator"] = not hasattr(bpy.types, "RFC_OT_import_bvh")
    common.result(**out)


if __name__ == "__main__":
    main(*sys.argv[1:])
