"""Train Motion Synthesizer -> one job across both stages -> cancel -> resume -> done, then Bake
Synthesis and Bake Crowd, all through the operators (polling by hand: no timers in background).

usage: python check_synth_ui.py WORKDIR CLIP.bvh CLIP.bvh [CLIP.bvh ...]   (clips of one skeleton)
"""
import json
import math
import os
import time
from types import SimpleNamespace

import common
from common import StubLayout

TINY_SYNTH = {"kinematic": {"cvae": {"enc_hidden": 32, "dec_hidden": 48, "mlp_hidden": 32, "z_dim": 8, "batch_size": 16},
                            "steps_per_iteration": 24, "data": {"stride": 3}},
              "control": {"env": {"num_envs": 2, "num_threads": 1},
                          "ppo": {"samples_per_iter": 128, "minibatch_size": 64, "epochs": 1, "policy_hidden": [32],
                                  "value_hidden": [32]},
                          "evaluation": {"seconds": 2}}}


def main(workdir, *clips):
    import bpy

    common.use_source_tree()
    from rfc_blender import anim_compat, jobs, prefs, synthesis, training
    from rfc_blender.ui import panel

    prefs.FALLBACK.jobs_dir = os.path.join(workdir, "jobs")
    prefs.FALLBACK.python_path = common.TRAIN_PYTHON
    arms = []
    for k, clip in enumerate(clips):
        assert bpy.ops.rfc.import_bvh(filepath=clip, mannequin=k == 0) == {"FINISHED"}
        arms.append(bpy.context.object)
    s = bpy.context.scene.rfc
    s.armature = arms[0]
    out = {}
    s.synth_actions.add().action = arms[0].animation_data.action
    try:
        bpy.ops.rfc.train_synth(iterations=1)
        out["one_action_error"] = "no error"
    except RuntimeError as err:
        out["one_action_error"] = str(err)
    s.synth_actions.clear()
    assert bpy.ops.rfc.synth_add_action(every=True) == {"FINISHED"}
    t0 = time.monotonic()
    assert bpy.ops.rfc.train_synth(iterations=4, overrides=json.dumps(TINY_SYNTH)) == {"FINISHED"}
    out["returned_s"] = time.monotonic() - t0
    info = training.JOBS[s.active_job]
    out["clips"] = len(os.listdir(os.path.join(info.job_dir, "clips")))
    stages = []

    def poll_until(cond, timeout=180):
        t = time.monotonic()
        while not cond(info):
            training.poll()
            if info.state == jobs.RUNNING and info.records and info.stage not in stages:
                stages.append(info.stage)
            assert time.monotonic() - t < timeout, f"timed out: {info.state} {info.message}"
            time.sleep(0.1)

    poll_until(lambda i: i.state == jobs.RUNNING and i.records)
    out["summary_kinematic"] = info.summary_line()
    out["curve_kinematic"] = info.curve_points()
    assert bpy.ops.rfc.cancel_job(job_dir=info.job_dir) == {"FINISHED"}
    poll_until(lambda i: i.state in jobs.FINAL)
    out["after_cancel"], out["can_resume"] = info.state, info.can_resume
    assert bpy.ops.rfc.resume_job(job_dir=info.job_dir) == {"FINISHED"}
    poll_until(lambda i: i.state in jobs.FINAL)
    out["final"], out["fraction"], out["message"] = info.state, info.fraction, info.message
    out["stages_seen"] = stages
    out["kinematic_iterations"] = [r["iteration"] for r in info.stage_records["kinematic"]]
    out["control_iterations"] = [r["iteration"] for r in info.stage_records["control"]]
    out["curve_control"] = info.curve_points()
    training.JOBS.clear()
    out["kinds"] = [j.kind for j in training.scan()]
    out["rescanned"] = [j.kind for j in training.sorted_jobs() if j.job_dir == info.job_dir]
    info = training.JOBS[info.job_dir]
    calls = []
    s.active_job = info.job_dir
    for cls in (panel.VIEW3D_PT_rfc_synth, panel.VIEW3D_PT_rfc_jobs):
        cls.draw(SimpleNamespace(layout=StubLayout(calls)), bpy.context)
    s.synth_source = "FOLDER"
    panel.VIEW3D_PT_rfc_synth.draw(SimpleNamespace(layout=StubLayout(calls)), bpy.context)
    out["drawn"] = sorted({name for name, _ in calls})
    s.synth_seconds, s.synth_seed = 2.0, 3
    out["bake_synth"] = sorted(bpy.ops.rfc.bake_synth("INVOKE_DEFAULT", job_dir=info.job_dir))  # no window: runs at once
    baked = [o for o in bpy.data.objects if synthesis.SEED_PROP in o]
    out["synth_frames"] = len(anim_compat.object_fcurves(baked[0])[0].keyframe_points)
    s.crowd_count, s.crowd_layout, s.crowd_facing, s.crowd_facing_deg = 2, "grid", "FIXED", 90.0
    out["crowd"] = sorted(bpy.ops.rfc.bake_crowd(job_dir=info.job_dir))
    crowd = [c for c in bpy.data.collections if synthesis.CROWD_TAG in c][0]
    chars = [o for o in crowd.objects if o.type == "ARMATURE"]
    out["crowd_characters"] = len(chars)
    out["crowd_facings_deg"] = [round(math.degrees(o.matrix_world.to_euler().z), 3) for o in chars]
    common.result(**out)


if __name__ == "__main__":
    common.run(main)
