"""Faults seen from the add-on's side (rfc_blender.jobs, no bpy in it), with real workers
training the real humanoid on the synthetic walk at tiny budgets: two Blender sessions on
one job, Blender closed and reopened while it trains, the evaluation killed, a full disk
while the result is written, and a training Python that is missing, too old or bare."""
import errno
import glob
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from core import cli
from core.mocap.synthetic import write_walk_bvh
from faults import record
from rfc_blender import jobs

ROOT = pathlib.Path(__file__).resolve().parents[1]
TINY = {"env": {"num_envs": 2, "num_threads": 1},
        "ppo": {"samples_per_iter": 128, "minibatch_size": 64, "epochs": 1, "policy_hidden": [32], "value_hidden": [32]}}


def new_job(tmp_path, name, iterations):
    clip = write_walk_bvh(str(tmp_path / "walk.bvh"), frames=60)
    job_dir = jobs.new_job_dir(tmp_path / "jobs", name)
    jobs.write_job(job_dir, jobs.job_config(clip, iterations=iterations, overrides=TINY), {"armature": "walk"})
    return job_dir


def until(cond, timeout=180, what="condition"):
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


# A second Blender session: another process with the add-on's job module, no shared state.
SESSION = f"""
import json, sys
sys.path.insert(0, {str(ROOT)!r})
from rfc_blender import jobs
info = jobs.JobInfo(sys.argv[1])
out = {{"seen": info.state}}
if sys.argv[2] == "resume":
    proc = info.relaunch(sys.executable)
    out["exit"] = proc.wait(timeout=300)
    info.refresh()
out["after"], out["message"], out["log"] = info.state, info.message, jobs.read_log_tail(info.job_dir)
print(json.dumps(out))
"""


def session(job_dir, action):
    proc = subprocess.run([sys.executable, "-c", SESSION, job_dir, action], capture_output=True, text=True,
                          timeout=400, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_two_sessions_on_one_job_and_blender_reopened_while_it_trains(tmp_path):
    job_dir = new_job(tmp_path, "walk", iterations=40)
    jobs.launch(job_dir, sys.executable)
    info = jobs.JobInfo(job_dir)
    until(lambda: (info.refresh(), len(info.records) >= 2)[1], what="two iterations")
    # Blender closed and reopened: a new process finds the job from disk, running.
    reopened = session(job_dir, "look")
    assert reopened["seen"] == "running", reopened
    # The other session presses Resume on the running job: its worker refuses, one line, and
    # both sessions still see the first worker running.
    other = session(job_dir, "resume")
    assert other["exit"] == 1 and other["after"] == "running", other
    refusal = [s for s in other["log"].splitlines() if s.startswith("error:")]
    assert refusal and "another worker (pid" in refusal[-1] and "Traceback" not in other["log"], other["log"][-800:]
    until(lambda: (info.refresh(), info.state in jobs.FINAL)[1], what="the job to end")
    assert info.state == "done", info.message
    its = [r["iteration"] for r in info.records]
    assert its == list(range(1, 41)), "the refused worker wrote no line"
    record("two Blender sessions resume one job", lost=None)
    record("Blender closed and reopened while training", lost=None)

    # The evaluation (Bake's `core evaluate`) killed midway, then run again: whole results.
    proc = jobs.start_evaluate(job_dir, sys.executable)
    time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert not os.path.exists(os.path.join(job_dir, "result.npz")) or np.load(os.path.join(job_dir, "result.npz"))
    metrics = jobs.evaluate(job_dir, sys.executable)
    with np.load(os.path.join(job_dir, "result.npz")) as z:
        assert z["qpos"].shape[0] > 1 and metrics["mpjpe_mm"] > 0
    record("SIGKILL of `core evaluate` (Bake's evaluation)", lost="the evaluation in flight (run again)")

    # A full disk while the result is written: one error line, the old result intact.
    before = pathlib.Path(job_dir, "result.npz").read_bytes()
    real_savez = np.savez

    def full(f, **arrays):
        f.write(b"PK partial")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), os.path.join(job_dir, "result.npz"))

    np.savez = full
    try:
        code = cli.main(["evaluate", job_dir, "--json"])
    finally:
        np.savez = real_savez
    assert code == 1
    assert pathlib.Path(job_dir, "result.npz").read_bytes() == before
    assert not glob.glob(os.path.join(job_dir, ".tmp-*"))
    record("No space left on device while result.npz is written", lost="the new result (old one intact)")


def old_python():
    """A real Python older than 3.10 on this machine (pyenv keeps several), or None."""
    found = sorted(glob.glob(os.path.expanduser("~/.pyenv/versions/3.[6-9].*/bin/python3")))
    return found[-1] if found else None


@pytest.mark.parametrize("case", ["missing", "too old", "bare"])
def test_a_bad_training_python_is_one_line_and_starts_nothing(tmp_path, case):
    if case == "missing":
        python, expect = str(tmp_path / "no" / "python3"), "is not an executable file"
    elif case == "too old":
        python, expect = old_python(), "training needs Python 3.10 or newer"
        if python is None:
            pytest.skip("no Python older than 3.10 on this machine")
    else:  # a real venv without numpy, mujoco, torch
        subprocess.run([getattr(sys, "_base_executable", sys.executable), "-m", "venv", "--without-pip",
                        str(tmp_path / "bare")], check=True)
        python, expect = jobs.venv_python(str(tmp_path / "bare")), "lacks numpy, mujoco, torch"
    with pytest.raises(RuntimeError) as e:
        jobs.usable_interpreter(python)
    message = str(e.value)
    assert expect in message and "\n" not in message and "preferences" in message, message
    record(f"training Python {case}", lost=None)
