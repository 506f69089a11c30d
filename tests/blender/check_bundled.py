"""Install the built extension zip and bake a crowd from the synthesizer it ships, untrained here.

usage: python check_bundled.py ZIP COUNT SECONDS   (BLENDER_USER_RESOURCES: a scratch folder)
In an empty scene: the Motion Synthesizer panel lists the bundled synthesizer; Bake Crowd on it
imports its rig (armature + mannequin) and bakes COUNT characters; a second Bake Synthesis
reuses that rig. Reports how far each character's evaluated bones are from its synthesis
result (placed where the character stands), and where the results were written.
"""
import math
import os
import sys
from types import SimpleNamespace

import numpy as np

import common
from check_synth_saved import evaluated_heads


class Layout:
    """A UILayout stand-in (panels never draw in background mode) that records what is drawn:
    calls (name, first argument, text) and the properties set on what they return."""

    def __init__(self, calls):
        object.__setattr__(self, "calls", calls)

    def __getattr__(self, name):
        def call(*args, **kwargs):
            self.calls.append((name, args[0] if args else "", kwargs.get("text", "")))
            return Layout(self.calls)
        return call

    def __setattr__(self, name, value):
        self.calls.append(("set", name, value))


def main(zip_path, count, seconds):
    import bpy

    assert str(common.ROOT) not in sys.path
    ret = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    assert ret == {"FINISHED"}, ret
    pkg = "bl_ext.user_default.rfc_blender.rfc_blender"
    bundled, synthesis, crowd_math = (sys.modules[f"{pkg}.{m}"] for m in ("bundled", "synthesis", "crowd_math"))
    prefs, bake, panel = sys.modules[f"{pkg}.prefs"], sys.modules[f"{pkg}.bake"], sys.modules[f"{pkg}.ui.panel"]
    # The installed add-on has its own preferences (FALLBACK is for a source-tree import).
    prefs.get(bpy.context).python_path = prefs.FALLBACK.python_path = common.TRAIN_PYTHON
    for obj in list(bpy.data.objects):  # an empty scene: no armature to bake onto
        bpy.data.objects.remove(obj)
    out = {"synthesizers": list(bundled.synthesizers())}
    folder = bundled.synthesizers()["cmu_locomotion"]
    out["folder"] = folder
    calls = []
    panel.VIEW3D_PT_rfc_synth.draw(SimpleNamespace(layout=Layout(calls)), bpy.context)
    out["panel_ops"] = sorted({first for name, first, _ in calls if name == "operator"})
    out["panel_labels"] = [text for name, _, text in calls if name == "label"]
    out["panel_job_dirs"] = sorted({v for name, key, v in calls if name == "set" and key == "job_dir"})
    s = bpy.context.scene.rfc
    s.crowd_count, s.synth_seconds, s.crowd_layout, s.synth_seed = int(count), float(seconds), "grid", 2
    out["crowd"] = sorted(bpy.ops.rfc.bake_crowd(job_dir=folder))
    rigs = [o for o in bpy.data.objects if bundled.is_rig(o, "cmu_locomotion")]
    out["rigs"] = [o.name for o in rigs]
    out["rig_mannequin"] = len([o for o in rigs[0].children if o.type == "MESH"]) if rigs else 0
    crowd = [c for c in bpy.data.collections if synthesis.CROWD_TAG in c][0]
    chars = sorted((o for o in crowd.objects if o.type == "ARMATURE"), key=lambda o: o.name)
    out["characters"] = len(chars)
    errs, results, seeds = [], [], []
    scene = bpy.context.scene
    for arm in chars:
        seed = int(arm[synthesis.SEED_PROP])
        seeds.append(seed)
        path = os.path.join(bundled.results_dir(bpy.context, folder), f"crowd2_seed{seed}_{float(seconds):g}s.npz")
        results.append(path)
        res = bake.load_result(folder, path=path)
        m = np.array(arm.matrix_world)
        placed = crowd_math.place_result(res, m[0, 3], m[1, 3], math.atan2(m[1, 0], m[0, 0]))
        frames = bake.result_frames(res, synthesis.synth_meta(bpy.context), scene)
        heads = evaluated_heads(arm, res["body_names"], frames)
        errs.append(float(np.linalg.norm(heads - placed["body_pos"], axis=-1).max() * 1000))
    out["pos_err_mm"] = max(errs)
    out["seeds"] = seeds
    out["results_outside_extension"] = all(not p.startswith(os.path.dirname(folder)) and os.path.exists(p)
                                           for p in results)
    out["frames"] = int(res["body_pos"].shape[0])
    out["synth"] = sorted(bpy.ops.rfc.bake_synth(job_dir=folder))
    out["rigs_after_synth"] = len([o for o in bpy.data.objects if bundled.is_rig(o, "cmu_locomotion")])
    out["synth_onto"] = [o.name for o in bpy.data.objects if synthesis.SEED_PROP in o and synthesis.CROWD_TAG not in o]
    common.result(**out)


if __name__ == "__main__":
    common.run(main)
