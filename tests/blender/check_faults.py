"""Bad input in the add-on (bpy, own process): every number property of the add-on set to
NaN / inf / 1e300 reads back finite within its hard limits; a BVH whose figure is 3.9 m
tall imports as the file says, and with Scale or Target Height to scale.

usage: python check_faults.py WORKDIR BIG_BVH
"""
import math
import os

import common


def rfc_property_owners(bpy):
    """(label, instance with the properties) of the add-on's settings the user types into
    (the preferences exist only for an installed add-on: their limits are checked below)."""
    return [("scene.rfc", bpy.context.scene.rfc)]


def numeric_properties(owner):
    for prop in owner.bl_rna.properties:
        if prop.type in ("INT", "FLOAT") and not prop.is_readonly:
            yield prop


def operator_limits(bpy):
    """{operator.prop: (hard_min, hard_max)} of every number property of the add-on's operators
    and preferences."""
    from rfc_blender import prefs

    out = {f"preferences.{p.identifier}": (p.hard_min, p.hard_max)
           for p in numeric_properties(prefs.RFCPreferences)}
    for name in dir(bpy.ops.rfc):
        rna = getattr(bpy.ops.rfc, name).get_rna_type()
        for prop in numeric_properties(type("o", (), {"bl_rna": rna})):
            out[f"rfc.{name}.{prop.identifier}"] = (prop.hard_min, prop.hard_max)
    return out


def height(obj, bpy):
    """Head-to-toe height (m) of an armature at its first frame, from its bones' world heads and tails."""
    bpy.context.scene.frame_set(int(obj.animation_data.action.frame_range[0]))
    bpy.context.view_layer.update()
    zs = [(obj.matrix_world @ b.head).z for b in obj.pose.bones] + [(obj.matrix_world @ b.tail).z for b in obj.pose.bones]
    return max(zs) - min(zs)


def main(workdir, big_bvh):
    import bpy

    common.use_source_tree()
    out = {"bad": [], "checked": 0, "limits": {}}
    for label, owner in rfc_property_owners(bpy):
        for prop in numeric_properties(owner):
            lo, hi = prop.hard_min, prop.hard_max
            out["limits"][f"{label}.{prop.identifier}"] = [lo, hi]
            for bad in (math.nan, math.inf, -math.inf, 1e300, -1e300):
                value = bad if prop.type == "FLOAT" else (int(min(max(bad, -2**31), 2**31 - 1)) if math.isfinite(bad) else 2**31 - 1)
                try:
                    if prop.array_length:
                        setattr(owner, prop.identifier, [value] * prop.array_length)
                    else:
                        setattr(owner, prop.identifier, value)
                except (TypeError, ValueError, OverflowError):
                    pass  # refused outright: fine, the old value stays
                got = getattr(owner, prop.identifier)
                got = list(got) if prop.array_length else [got]
                if not all(math.isfinite(g) and lo <= g <= hi for g in got):
                    out["bad"].append(f"{label}.{prop.identifier} = {bad} -> {got}")
                out["checked"] += 1
    out["operator_limits"] = operator_limits(bpy)

    kept = {"up_axis": "auto"}
    assert bpy.ops.rfc.import_bvh(filepath=big_bvh, mannequin=False, **kept) == {"FINISHED"}
    out["height_as_is"] = height(bpy.context.object, bpy)
    assert bpy.ops.rfc.import_bvh(filepath=big_bvh, mannequin=False, scale=0.5) == {"FINISHED"}
    out["height_half"] = height(bpy.context.object, bpy)
    assert bpy.ops.rfc.import_bvh(filepath=big_bvh, mannequin=False, target_height=1.7) == {"FINISHED"}
    out["height_target"] = height(bpy.context.object, bpy)
    out["import_units"] = bpy.context.object.get("rfc_import", "")
    out["nan_export"] = nan_in_an_action(bpy, workdir)
    common.result(**out)


def nan_in_an_action(bpy, workdir):
    """A NaN key on a bone's rotation F-curve: Train RFC refuses in one line, no job is made."""
    from rfc_blender import anim_compat, prefs

    obj = bpy.context.object
    bone = obj.pose.bones[1].name
    fc = next(f for f in anim_compat.object_fcurves(obj) if f'"{bone}"' in f.data_path and "rotation" in f.data_path)
    fc.keyframe_points[3].co = (fc.keyframe_points[3].co[0], float("nan"))
    prefs.FALLBACK.jobs_dir = os.path.join(workdir, "jobs")
    prefs.FALLBACK.python_path = common.TRAIN_PYTHON
    bpy.context.scene.rfc.armature = obj
    try:
        bpy.ops.rfc.train(iterations=1)
        message = ""
    except RuntimeError as err:  # the operator's ERROR report
        message = str(err)
    jobs_dir = prefs.FALLBACK.jobs_dir
    return {"message": message, "jobs": os.listdir(jobs_dir) if os.path.isdir(jobs_dir) else [], "bone": bone}


if __name__ == "__main__":
    common.run(main)
