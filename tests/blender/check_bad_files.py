"""Bad files through the import operators: an error report, CANCELLED, nothing added.

usage: python check_bad_files.py ASF FILE...   (ASF: skeleton for the .amc files)
"""
import sys

import common


def main(asf, *paths):
    import bpy

    common.use_source_tree()
    out = []
    for path in paths:
        before = common.scene_counts()
        kwargs = {"filepath": path}
        if path.lower().endswith(".amc"):
            op, kwargs["asf"] = bpy.ops.rfc.import_amc, asf
        elif path.lower().endswith(".asf"):
            op = bpy.ops.rfc.import_amc
            kwargs["filepath"], kwargs["asf"] = path.replace("asf_missing_hierarchy.asf", "ok_16_15_first20.amc"), path
        else:
            op = bpy.ops.rfc.import_bvh
        try:
            ret, message = op(**kwargs), ""
        except RuntimeError as err:  # bpy.ops raises with the operator's ERROR report
            ret, message = {"CANCELLED"}, str(err)
        out.append({"path": path, "ret": sorted(ret), "message": message,
                    "added": {k: v - before[k] for k, v in common.scene_counts().items()}})
    common.result(files=out)


if __name__ == "__main__":
    main(*sys.argv[1:])
