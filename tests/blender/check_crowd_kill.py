"""A synthesis worker killed mid-crowd (bpy, own process): Bake Crowd from the bundled
synthesizer, one worker process per character, and character 1's worker gets SIGKILL while
it runs. With On Failure "bake-none" (in an empty scene) nothing is added; with "bake-others"
the other characters are baked and the collection holds exactly them.

usage: python check_crowd_kill.py WORKDIR COUNT SECONDS
"""
import math
import os
import signal
import sys
import time

import numpy as np

import common
from check_synth_saved import evaluated_heads

VICTIM = 1  # the character whose worker is killed


def scene_state(bpy):
    """Names of everything a crowd bake may add."""
    return {kind: sorted(x.name for x in getattr(bpy.data, kind))
            for kind in ("objects", "collections", "actions", "armatures", "meshes")}


def bake_with_kill(bpy, synthesis, folder, count, seconds, seed, on_failure):
    """Run a CrowdBake, SIGKILL character VICTIM's worker once it has run 0.5 s; returns (crowd, kill info)."""
    crowd = synthesis.CrowdBake(bpy.context, folder, None, count, seconds, seed=seed, workers=count,
                                on_failure=on_failure)
    assert len(crowd.pool.workers) == count, "one worker process per character"
    worker = next(w for w in crowd.pool.workers if w["tasks"][0]["index"] == VICTIM)
    kill = {}
    while not crowd.step():
        proc = worker["proc"]
        if not kill and proc is not None and time.perf_counter() - worker["since"] > 0.5:
            kill = {"pid": proc.pid, "was_running": proc.poll() is None and worker["done"] == 0,
                    "result_written": os.path.exists(worker["tasks"][0]["out"])}
            os.kill(proc.pid, signal.SIGKILL)
        time.sleep(0.05)
    kill["returncode"] = worker["proc"].returncode
    kill["victim_result_exists"] = os.path.exists(worker["tasks"][0]["out"])
    return crowd, kill


def main(workdir, count, seconds):
    import bpy

    common.use_source_tree()
    from rfc_blender import bake, bundled, crowd_math, prefs, synthesis

    prefs.FALLBACK.jobs_dir = os.path.join(workdir, "jobs")
    prefs.FALLBACK.python_path = common.TRAIN_PYTHON
    count, seconds = int(count), float(seconds)
    for obj in list(bpy.data.objects):  # an empty scene: the crowd imports the bundled rig
        bpy.data.objects.remove(obj)
    folder = bundled.synthesizers()["cmu_locomotion"]
    out = {}

    before = scene_state(bpy)
    crowd, kill = bake_with_kill(bpy, synthesis, folder, count, seconds, seed=4, on_failure="bake-none")
    out["none"] = {"kill": kill, "line": crowd.failure_line(), "failed": [(k, s) for k, s, _ in crowd.failed],
                   "discarded": crowd.discarded, "same_scene": scene_state(bpy) == before,
                   "summary": crowd.summary()}

    rig, _ = bundled.ensure_rig(bpy.context, folder)
    before = scene_state(bpy)
    crowd, kill = bake_with_kill(bpy, synthesis, folder, count, seconds, seed=3, on_failure="bake-others")
    after = scene_state(bpy)
    coll = crowd.collection
    chars = sorted((o for o in coll.objects if o.type == "ARMATURE"), key=lambda o: o.name)
    members = {o.name for o in coll.all_objects}
    errs = []
    for arm in chars:
        task = crowd.pool.tasks[[c is arm for c in crowd.characters].index(True)]
        res = bake.load_result(folder, path=task["out"])
        m = np.array(arm.matrix_world)
        placed = crowd_math.place_result(res, m[0, 3], m[1, 3], math.atan2(m[1, 0], m[0, 0]))
        frames = bake.result_frames(res, synthesis.synth_meta(bpy.context), bpy.context.scene)
        heads = evaluated_heads(arm, res["body_names"], frames)
        errs.append(float(np.linalg.norm(heads - placed["body_pos"], axis=-1).max() * 1000))
    new_objects = set(after["objects"]) - set(before["objects"])
    out["others"] = {
        "kill": kill, "line": crowd.failure_line(), "failed": [(k, s) for k, s, _ in crowd.failed],
        "characters": [o.name for o in chars], "char_seeds": [int(o[synthesis.SEED_PROP]) for o in chars],
        "action_seeds": sorted(int(o.animation_data.action[synthesis.SEED_PROP]) for o in chars),
        "new_actions": len(set(after["actions"]) - set(before["actions"])),
        "new_objects_all_in_collection": new_objects == members,
        "members_are_baked": all(o.parent in chars or o in chars for o in coll.all_objects),
        "victim_objects": sorted(n for n in after["objects"] if f"_crowd_{VICTIM:03d}" in n),
        "new_collections": sorted(set(after["collections"]) - set(before["collections"])),
        "collection": coll.name, "pos_err_mm": errs, "rig": rig.name,
    }
    common.result(**out)


if __name__ == "__main__":
    common.run(main)
