"""The quality readout and Bake Physics while a job still trains.

usage: python check_quality.py WORKDIR
1. A job folder written by hand (status 'running' with this process's pid, evals.jsonl of
   three evaluations: a fall, the best, a later worse one): the panels draw its figures.
2. A real tiny job (evaluating every second): once best.pt is there, Bake Physics runs
   while the worker still trains, from best.pt (metrics.json says which), then the job is
   cancelled.
"""
import json
import os
import shutil
import time
from types import SimpleNamespace

import common

TINY = {"env": {"num_envs": 2, "num_threads": 1},
        "ppo": {"samples_per_iter": 128, "minibatch_size": 64, "epochs": 1, "policy_hidden": [32],
                "value_hidden": [32]},
        "evaluation": {"interval_s": 1.0}}
EVALS = [
    {"iteration": 1, "samples": 2000, "wall_s": 30.0, "success": False, "fall_frame": 22, "frames": 60,
     "mpjpe_mm": 277.0, "mpjpe_root_mm": 120.0, "residual_force_mean_n": 300.0,
     "residual_force_body_weight_ratio": 0.43, "foot_skating_m_s": 0.3, "ref_foot_skating_m_s": 0.05,
     "ground_penetration_mm": 23.0, "best": True},
    {"iteration": 40, "samples": 80000, "wall_s": 120.0, "success": True, "fall_frame": None, "frames": 60,
     "mpjpe_mm": 85.4, "mpjpe_root_mm": 39.6, "residual_force_mean_n": 84.0,
     "residual_force_body_weight_ratio": 0.121, "foot_skating_m_s": 0.08, "ref_foot_skating_m_s": 0.05,
     "ground_penetration_mm": 6.0, "best": True},
    {"iteration": 50, "samples": 100000, "wall_s": 150.0, "success": True, "fall_frame": None, "frames": 60,
     "mpjpe_mm": 92.2, "mpjpe_root_mm": 45.1, "residual_force_mean_n": 70.0,
     "residual_force_body_weight_ratio": 0.101, "foot_skating_m_s": 0.07, "ref_foot_skating_m_s": 0.05,
     "ground_penetration_mm": 5.0, "best": False},
]


def draw(bpy, job_dir):
    """The labels and operator texts the Train RFC and Jobs panels draw with job_dir selected."""
    from rfc_blender.ui import panel

    calls = []
    bpy.context.scene.rfc.active_job = job_dir
    for cls in (panel.VIEW3D_PT_rfc_train, panel.VIEW3D_PT_rfc_jobs):
        cls.draw(SimpleNamespace(layout=common.StubLayout(calls)), bpy.context)
    return calls


def hand_written_job(bpy, training, root, obj_name):
    job = os.path.join(root, "by-hand")
    os.makedirs(job)
    for name, obj in (("job.json", {"clip": "motion.npz", "budget": {"minutes": 3.0}}),
                      ("blender.json", {"armature": obj_name}),
                      ("status.json", {"state": "running", "pid": os.getpid()})):
        with open(os.path.join(job, name), "w") as f:
            json.dump(obj, f)
    with open(os.path.join(job, "progress.jsonl"), "w") as f:
        for k in range(1, 51):
            f.write(json.dumps({"iteration": k, "samples": 2000 * k, "wall_s": 3.0 * k,
                                "imitation_return": 10.0 + k}) + "\n")
    with open(os.path.join(job, "evals.jsonl"), "w") as f:
        f.writelines(json.dumps(e) + "\n" for e in EVALS)
    open(os.path.join(job, "best.pt"), "wb").close()  # only its presence matters to the panel
    training.scan()
    info = training.JOBS[job]
    info.refresh()
    calls = draw(bpy, job)
    import numpy as np

    from rfc_blender import png

    preview = training.curve_previews()[f"{info.job_dir}|{info.curve_version}"]
    pixels = np.empty(len(preview.image_pixels_float), np.float32)
    preview.image_pixels_float.foreach_get(pixels)
    want = png.to_blender_pixels(info.curve_pixels(1))
    return {"preview_size": list(preview.image_size), "preview_err": float(np.abs(pixels - want).max()),
            "hand_state": info.state, "hand_labels": [t for n, t in calls if n == "label"],
            "hand_operators": [t for n, t in calls if n == "operator"], "hand_summary": info.summary_line(),
            "hand_best_iteration": info.best_eval.get("iteration")}


def main(workdir):
    import bpy

    common.use_source_tree()
    from core.mocap.synthetic import write_walk_bvh
    from rfc_blender import jobs, prefs, training

    prefs.FALLBACK.jobs_dir = os.path.join(workdir, "jobs")
    prefs.FALLBACK.python_path = common.TRAIN_PYTHON
    os.makedirs(prefs.FALLBACK.jobs_dir)
    bvh = write_walk_bvh(os.path.join(workdir, "walk.bvh"), frames=60)
    assert bpy.ops.rfc.import_bvh(filepath=bvh, mannequin=False) == {"FINISHED"}
    obj = bpy.context.object
    bpy.context.scene.rfc.armature = obj
    out = hand_written_job(bpy, training, prefs.FALLBACK.jobs_dir, obj.name)
    shutil.rmtree(os.path.join(prefs.FALLBACK.jobs_dir, "by-hand"))
    training.JOBS.clear()

    info = training.start(bpy.context, obj, iterations=5000, overrides=TINY)
    t0 = time.monotonic()
    while not (info.evals and os.path.exists(os.path.join(info.job_dir, "best.pt"))):
        info.refresh()
        assert info.state not in jobs.FINAL and time.monotonic() - t0 < 120, (info.state, info.message)
        time.sleep(0.2)
    out["can_bake_running"] = info.can_bake
    out["stale_before"] = jobs.result_is_stale(info.job_dir)
    ret = bpy.ops.rfc.bake(job_dir=info.job_dir)
    info.refresh()
    out["bake"] = sorted(ret)
    out["state_after_bake"] = info.state
    out["policy_pt_after_bake"] = os.path.exists(os.path.join(info.job_dir, "policy.pt"))
    with open(os.path.join(info.job_dir, "metrics.json")) as f:
        metrics = json.load(f)
    out["metrics_policy"], out["metrics_iteration"] = metrics.get("policy"), metrics.get("policy_iteration")
    out["best_iterations"] = [e["iteration"] for e in jobs.read_jsonl(os.path.join(info.job_dir, "evals.jsonl"))
                              if e.get("best")]
    out["baked"] = bpy.data.objects.get(f"{obj.name}_RFC") is not None
    out["real_labels"] = [t for n, t in draw(bpy, info.job_dir) if n == "label"]
    training.cancel(info)
    jobs.wait(info, timeout_s=60)
    out["final_state"] = info.state
    common.result(**out)


if __name__ == "__main__":
    common.run(main)
