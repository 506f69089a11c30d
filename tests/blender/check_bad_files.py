"""Bad files through the import operators: an error report, CANCELLED, nothing added.

usage: python check_bad_files.py JSON   JSON: a list of [file, asf] ("" asf: the operator's auto-find)
An .asf as file is imported as the skeleton of the AMC given as its asf.
"""
import json
import sys

import common


def main(spec):
    import bpy

    common.use_source_tree()
    out = []
    for path, asf in json.loads(spec):
        before = common.scene_counts()
        if path.lower().endswith(".bvh"):
            op, kwargs = bpy.ops.rfc.import_bvh, {"filepath": path}
        elif path.lower().endswith(".asf"):
            op, kwargs = bpy.ops.rfc.import_amc, {"filepath": asf, "asf": path}
        else:
            op, kwargs = bpy.ops.rfc.import_amc, {"filepath": path, "asf": asf}
        try:
            ret, message = op(**kwargs), ""
        except RuntimeError as err:  # bpy.ops raises with the operator's ERROR report
            ret, message = {"CANCELLED"}, str(err)
        out.append({"path": path, "ret": sorted(ret), "message": message,
                    "added": {k: v - before[k] for k, v in common.scene_counts().items()}})
    common.result(files=out)


if __name__ == "__main__":
    common.run(main)
