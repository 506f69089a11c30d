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
    # Train and bake from the installed copy: the worker runs the bundled core from the extension folder.
    jobs_mod = sys.modules[module + ".rfc_blender.jobs"]
    prefs_mod = sys.modules[module + ".rfc_blender.prefs"]
    training = sys.modules[module + ".rfc_blender.training"]
    addon_prefs = bpy.context.preferences.addons[module].preferences
    addon_prefs.python_path = common.TRAIN_PYTHON
    out["prefs_class"] = type(addon_prefs).__name__
    out["engine_root"] = jobs_mod.ENGINE_ROOT
    bpy.context.scene.rfc.armature = obj
    tiny = {"env": {"num_envs": 2, "num_threads": 1},
            "ppo": {"samples_per_iter": 128, "minibatch_size": 64, "epochs": 1, "policy_hidden": [32],
                    "value_hidden": [32]}}
    import json

    out["train"] = sorted(bpy.ops.rfc.train(iterations=1, overrides=json.dumps(tiny), wait=True))
    info = training.JOBS[bpy.context.scene.rfc.active_job]
    out["job_dir"], out["job_state"] = info.job_dir, info.state
    out["jobs_root"] = prefs_mod.jobs_root()
    out["bake"] = sorted(bpy.ops.rfc.bake(job_dir=info.job_dir))
    out["baked"] = f"{obj.name}_RFC" in bpy.data.objects
    bpy.ops.preferences.addon_disable(module=module)
    out["disabled_removes_operator"] = not hasattr(bpy.types, "RFC_OT_import_bvh")
    common.result(**out)


if __name__ == "__main__":
    common.run(main)
