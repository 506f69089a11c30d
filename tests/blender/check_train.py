"""Train -> progress -> cancel -> resume -> done through the operators, polling by hand.

usage: python check_train.py WORKDIR
Background mode has no timers, so the script calls `training.poll()` (the timer function)
itself. Also: the jobs are found again from disk, a worker that cannot import torch or
mujoco and one that died while 'running' give a clear message.
"""
import json
import os
import subprocess
import sys
import time

import common

TINY = {"env": {"num_envs": 2, "num_threads": 1},
        "ppo": {"samples_per_iter": 128, "minibatch_size": 64, "epochs": 1, "policy_hidden": [32],
                "value_hidden": [32]}}


def poll_until(training, info, cond, timeout=120):
    t0 = time.monotonic()
    while not cond(info):
        training.poll()
        assert time.monotonic() - t0 < timeout, f"timed out: {info.state} {info.message}"
        time.sleep(0.2)


def draw_panels(bpy, prefs, training):
    """Run the sidebar panels' and the preferences' draw() with jobs in every state."""
    from types import SimpleNamespace

    from rfc_blender.ui import panel

    calls = []
    ctx = bpy.context
    for job in training.sorted_jobs():
        ctx.scene.rfc.active_job = job.job_dir
        for cls in (panel.VIEW3D_PT_rfc_import, panel.VIEW3D_PT_rfc_train, panel.VIEW3D_PT_rfc_jobs):
            cls.draw(SimpleNamespace(layout=common.StubLayout(calls)), ctx)
    prefs.RFCPreferences.draw(SimpleNamespace(layout=common.StubLayout(calls)), ctx)
    return sorted({name for name, _ in calls})


def main(workdir):
    import bpy

    common.use_source_tree()
    from core.mocap.synthetic import write_walk_bvh
    from rfc_blender import jobs, prefs, training

    prefs.FALLBACK.jobs_dir = os.path.join(workdir, "jobs")
    prefs.FALLBACK.python_path = common.TRAIN_PYTHON
    bvh = write_walk_bvh(os.path.join(workdir, "walk.bvh"), frames=60)
    assert bpy.ops.rfc.import_bvh(filepath=bvh, mannequin=False) == {"FINISHED"}
    obj = bpy.context.object
    bpy.context.scene.rfc.armature = obj
    out = {"default_threads": prefs.get(bpy.context).threads}
    prefs.FALLBACK.threads = 1  # the preference is the worker's --threads: one, for a tiny job
    t0 = time.monotonic()
    assert bpy.ops.rfc.train(iterations=30, overrides=json.dumps(TINY)) == {"FINISHED"}
    out["train_returned_s"] = time.monotonic() - t0
    info = training.JOBS[bpy.context.scene.rfc.active_job]
    progress = os.path.join(info.job_dir, "progress.jsonl")
    if os.path.exists(progress):
        with open(progress) as f:
            out["iterations_at_return"] = sum(1 for _ in f)
    else:
        out["iterations_at_return"] = 0
    out["files"] = sorted(os.listdir(info.job_dir))
    with open(os.path.join(info.job_dir, jobs.LOG)) as f:
        out["worker_command"] = f.readline().split()
    poll_until(training, info, lambda i: i.state == jobs.RUNNING and len(i.records) >= 2)
    out["fraction_running"] = info.fraction
    out["eta"] = info.eta_s
    out["summary"] = info.summary_line()
    # Reopening Blender while it runs: a fresh registry finds the running job by its pid.
    training.JOBS.clear()
    again = [j for j in training.scan() if j.name == info.name]
    out["rescanned_running"] = [j.state for j in again]
    info = again[0]
    assert bpy.ops.rfc.cancel_job(job_dir=info.job_dir) == {"FINISHED"}
    poll_until(training, info, lambda i: i.state in jobs.FINAL)
    out["after_cancel"] = info.state
    out["iterations_at_cancel"] = len(info.records)
    out["curve_png"] = os.path.exists(os.path.join(info.job_dir, jobs.CURVE_PNG))
    out["can_resume"] = info.can_resume
    assert bpy.ops.rfc.resume_job(job_dir=info.job_dir) == {"FINISHED"}
    poll_until(training, info, lambda i: i.state == jobs.DONE)
    out["evaluating_after_done"] = jobs.evaluating(info.job_dir)
    # Its result may already be the best policy's (evaluated at the cancel, no better one since).
    out["stale_when_done"] = jobs.result_is_stale(info.job_dir)
    out["iterations"] = [r["iteration"] for r in info.records]
    out["fraction_done"] = info.fraction
    keys = []
    for _ in range(2):  # icon ids are 0 in background mode (no previews are drawn): check the keys
        training.curve_icon(info)
        keys.append([k for k in training.curve_previews().keys() if k.startswith(info.job_dir)])
        info.curve_version += 1
    out["preview_keys"] = keys
    img = training.curve_image(info)
    out["curve_image"] = list(img.size)

    # Reopening: a fresh registry finds the job from disk.
    training.JOBS.clear()
    found = training.scan()
    out["rescanned"] = [(j.name == info.name, j.state) for j in found]

    # A worker whose Python lacks torch/mujoco: a message naming the module.
    bare = os.path.join(workdir, "bare_python")
    with open(bare, "w") as f:
        f.write("#!/bin/sh\nexec %s -S -c \"import sys; sys.path[:] = [p for p in sys.path if 'site-packages' not in p]; "
                "import torch\" \"$@\"\n" % sys.executable)
    os.chmod(bare, 0o755)
    bad = training.start(bpy.context, obj, iterations=1, overrides=TINY, python=bare, from_file=True)
    poll_until(training, bad, lambda i: i.state == jobs.FAILED, timeout=60)
    out["bare_message"] = bad.message
    with open(os.path.join(bad.job_dir, jobs.JOB_CONFIG)) as f:
        out["from_file_clip"] = json.load(f)["clip"]
    out["from_file_files"] = sorted(os.listdir(bad.job_dir))
    out["from_file_meta"] = bad.meta

    # A worker killed while running (status still 'running', pid gone).
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    ghost = os.path.join(prefs.jobs_root(), "ghost")
    os.makedirs(ghost)
    with open(os.path.join(ghost, "status.json"), "w") as f:
        json.dump({"state": "running", "pid": dead.pid, "error": None}, f)
    out["ghost"] = [(j.state, j.message) for j in training.scan() if j.name == "ghost"][0]
    out["drawn"] = draw_panels(bpy, prefs, training)
    scene = bpy.context.scene
    scene.rfc.mode, scene.rfc.explicit_bodies = "explicit", "Hips, NoSuchBone"
    before = len(os.listdir(prefs.jobs_root()))
    try:
        bpy.ops.rfc.train(iterations=1)
        out["bad_bodies"] = "no error"
    except RuntimeError as err:
        out["bad_bodies"] = str(err)
    out["bad_bodies_left_nothing"] = len(os.listdir(prefs.jobs_root())) == before
    # The panel's Motion Kind reaches the job config (a one-iteration job, stopped at once);
    # its default, Auto, leaves the kind to the engine (core.motion_kind).
    out["motion_kind_default"] = scene.rfc.motion_kind
    scene.rfc.mode, scene.rfc.motion_kind = "implicit", "run"
    assert bpy.ops.rfc.train(iterations=1, overrides=json.dumps(TINY)) == {"FINISHED"}
    with open(os.path.join(scene.rfc.active_job, jobs.JOB_CONFIG)) as f:
        out["motion_kind_config"] = json.load(f).get("motion")
    kind_job = training.JOBS[scene.rfc.active_job]
    training.cancel(kind_job)
    poll_until(training, kind_job, lambda i: i.state in (jobs.DONE, jobs.CANCELLED, jobs.FAILED), timeout=120)
    t0 = time.monotonic()
    jobs.evaluate(info.job_dir, common.TRAIN_PYTHON)  # waits for the background evaluation the poller started
    out["result_after_wait"] = not jobs.result_is_stale(info.job_dir)
    out["evaluate_wait_s"] = time.monotonic() - t0
    report = prefs.check_environment()
    out["check_ok"], out["check_lines"] = report["ok"], report["lines"]
    common.result(**out)


if __name__ == "__main__":
    common.run(main)
