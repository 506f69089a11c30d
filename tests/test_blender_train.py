"""Train RFC from Blender (bpy, own process): the operator returns at once, the poller follows
progress, Cancel checkpoints, Resume finishes with continuous iteration numbers, jobs are found
again from disk, and broken workers give a clear message."""
import os

from blender.runner import run_script


def test_train_cancel_resume_done(tmp_path):
    out = run_script("check_train.py", tmp_path, user_dir=tmp_path, timeout=240)
    # The job trains 30 iterations; the operator returns before the worker has done them. The
    # time bound only catches a blocking call: under the parallel suite it took up to 5.3 s.
    assert out["iterations_at_return"] < 30 and out["train_returned_s"] < 15, "Train RFC must not wait for the worker"
    assert {"job.json", "motion.npz", "blender.json", "worker.pid"} <= set(out["files"])
    # New jobs use every core (up to 8) unless told otherwise; the preference is the worker's --threads.
    assert out["default_threads"] == max(1, min(len(os.sched_getaffinity(0)), 8))
    command = out["worker_command"]
    assert command[command.index("--threads") + 1] == "1", command
    assert 0 < out["fraction_running"] < 1 and out["eta"] is not None and "ETA" in out["summary"]
    assert out["rescanned_running"] == ["running"], "a running job is found again from disk"
    assert out["after_cancel"] == "cancelled" and out["can_resume"] and out["curve_png"]
    assert out["iterations"] == list(range(1, 31)), "resume keeps counting"
    (first,), (second,) = out["preview_keys"]  # a new preview per curve version, the old one released
    assert first != second
    assert out["evaluating_after_done"] or not out["stale_when_done"], "the poller evaluates a finished job"
    assert out["result_after_wait"], "a stale result is evaluated again"
    assert out["fraction_done"] == 1.0 and out["curve_image"] == [512, 320], "the 2x curve"
    assert out["rescanned"] == [[True, "done"]]
    assert "lacks the module 'torch'" in out["bare_message"]
    assert out["from_file_clip"].endswith("walk.bvh") and "motion.npz" not in out["from_file_files"]
    assert out["from_file_meta"]["motion"] == "file" and out["from_file_meta"]["key_fps"] == 30.0
    assert out["ghost"][0] == "failed" and "died" in out["ghost"][1]
    assert {"progress", "operator", "prop"} <= set(out["drawn"]), "the panels draw with jobs in every state"
    assert "'NoSuchBone'" in out["bad_bodies"] and out["bad_bodies_left_nothing"]
    assert out["motion_kind_config"] == "run", "the panel's Motion Kind is the job's"
    assert out["motion_kind_default"] == "auto"
    assert out["check_ok"] and "torch" in out["check_lines"][0]
