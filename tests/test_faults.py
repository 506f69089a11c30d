"""Fault injection into real (toy-env) training jobs: SIGKILL at seeded random moments
(also inside the checkpoint write and inside an evaluation), damaged job files, a full disk
and a read-only folder, the job folder renamed or deleted under a running worker. Each case
checks what the issue promises and adds a row to the fault table (tests/faults.py)."""
import errno
import json
import os
import pathlib
import random
import shutil
import signal
import subprocess
import sys
import time

import pytest
import torch

from core import cli
from core.errors import JobFileError
from core.jobs import Budget, load_checkpoint, read_progress, read_status, run_training
from core.jobs.checkpoint import load_policy
from core.jobs.evals import read_evals
from core.ppo import ppo_config
from faults import record
from toy_env import TOY_PPO, PointMassEnv

ROOT = pathlib.Path(__file__).resolve().parents[1]
CFG = ppo_config("fast", **TOY_PPO)

# A worker on the toy env (each iteration ~0.1 s: step_delay), with a real in-training
# evaluation (the mean policy plays 32 steps; its distance to the targets is the "MPJPE").
# `slow` stretches one phase so a kill can be aimed at it: "checkpoint" writes the first
# half of each checkpoint, touches the marker, waits, writes the rest; "evaluate" touches
# the marker and waits inside every evaluation. Workers are forked from a zygote process
# that imported torch once (a fresh interpreter per draw costs seconds on a loaded machine);
# the zygote runs no torch code itself, so forking it is safe.
ZYGOTE = f"""
import io, os, pathlib, signal, sys, time, traceback
sys.path[:0] = [{str(ROOT)!r}, {str(ROOT / 'tests')!r}]
import numpy as np, torch
from toy_env import PointMassEnv, TOY_PPO
from core.jobs import Budget, run_training
from core.ppo import ppo_config

def worker(job, slow, marker):
    marker = pathlib.Path(marker)

    def evaluate(policy):
        if slow == "evaluate":
            marker.touch()
            time.sleep(0.4)
        env = PointMassEnv(num_envs=4, seed=7)
        obs = env.reset()
        for _ in range(32):
            obs, _, _, _ = env.step(policy(obs))
        d = float(np.linalg.norm(env.pos - env.target, axis=1).mean())
        return {{"success": d < 0.2, "frames_tracked": 32, "mpjpe_mm": 1000 * d}}

    if slow == "checkpoint":
        save = torch.save
        def slow_save(obj, f):
            buf = io.BytesIO()
            save(obj, buf)
            data = buf.getvalue()
            f.write(data[: len(data) // 2])
            f.flush()
            if "ppo" in obj:  # a checkpoint, not a policy
                marker.touch()
                time.sleep(0.4)
            f.write(data[len(data) // 2:])
        torch.save = slow_save
    run_training(lambda: PointMassEnv(step_delay=0.003), ppo_config("fast", **TOY_PPO), Budget(iterations=10**6),
                 job, resume=True, evaluate=evaluate, eval_interval_s=0.3)

signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # dead workers are reaped at once
for line in sys.stdin:
    job, slow, marker, err = line.split()
    pid = os.fork()
    if pid == 0:
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        os.dup2(os.open(err, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), 2)
        try:
            worker(job, slow, marker)
            os._exit(0)
        except BaseException:
            traceback.print_exc()
            sys.stderr.flush()
            os._exit(1)
    print(pid, flush=True)
"""


class Zygote:
    """Starts toy workers on demand (see ZYGOTE); `start` returns a Worker."""

    def __init__(self, tmp_path):
        self.tmp = tmp_path
        self.proc = subprocess.Popen([sys.executable, "-c", ZYGOTE], cwd=ROOT, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)

    def start(self, job_dir, slow="none", marker=None):
        marker, err = marker or self.tmp / "marker", self.tmp / "worker.err"
        self.proc.stdin.write(f"{job_dir} {slow} {marker} {err}\n")
        self.proc.stdin.flush()
        return Worker(int(self.proc.stdout.readline()), err)

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


class Worker:
    def __init__(self, pid, err):
        self.pid, self.err = pid, err

    def alive(self):
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return False
        return True

    def stderr(self):
        return self.err.read_text() if self.err.exists() else ""

    def kill(self):
        os.kill(self.pid, signal.SIGKILL)
        self.wait_gone()

    def wait_gone(self, timeout=30):
        deadline = time.monotonic() + timeout
        while self.alive():
            assert time.monotonic() < deadline, "the worker does not stop"
            time.sleep(0.01)


@pytest.fixture
def zygote(tmp_path):
    z = Zygote(tmp_path)
    yield z
    z.close()


def wait_for(cond, worker, timeout=60):
    deadline = time.monotonic() + timeout
    while not cond():
        assert worker.alive(), f"worker exited early: {worker.stderr()[-2000:]}"
        assert time.monotonic() < deadline, "the worker made no progress"
        time.sleep(0.01)


def iterations(job_dir, name="progress"):
    recs = read_progress(job_dir) if name == "progress" else read_evals(job_dir)
    return [r["iteration"] for r in recs]


def test_sigkill_at_seeded_random_moments_loses_at_most_the_iteration_in_flight(tmp_path, zygote):
    """20 draws on one job, each a SIGKILL then a resume: 12 at a random moment, 4 inside a
    checkpoint write (half of it on disk), 4 inside an evaluation."""
    rng = random.Random(16)
    draws = ["random"] * 12 + ["checkpoint"] * 4 + ["evaluate"] * 4
    rng.shuffle(draws)
    job, marker = tmp_path / "job", tmp_path / "marker"
    lost_total = 0
    for kind in draws:
        marker.unlink(missing_ok=True)
        before = load_checkpoint(job)[0]["iteration"] if job.exists() else 0  # what the resume keeps
        worker = zygote.start(job, slow=kind if kind != "random" else "none", marker=marker)
        wait_for(lambda: len(read_progress(job)) >= before + 1, worker)
        if kind == "random":
            time.sleep(rng.uniform(0.0, 0.3))
        else:
            wait_for(marker.exists, worker)
            time.sleep(rng.uniform(0.0, 0.3))  # somewhere inside the 0.4 s of the phase
        worker.kill()
        lines, ckpt = len(read_progress(job)), load_checkpoint(job)[0]["iteration"]
        assert ckpt <= lines <= ckpt + 1, "the checkpoint is at most the iteration in flight behind the log"
        lost_total += lines - ckpt
    # The last resume runs to a budget in this process: numbering continuous, each iteration once.
    last = load_checkpoint(job)[0]["iteration"]
    res = run_training(PointMassEnv, CFG, Budget(iterations=last + 2), job, resume=True)
    assert res.state == "done" and iterations(job) == list(range(1, last + 3))
    assert [r["samples"] for r in read_progress(job)] == [512 * i for i in range(1, last + 3)]
    evals = iterations(job, "evals")
    assert evals == sorted(set(evals)) and evals and evals[-1] <= last, "evaluations: none twice, none newer than the log"
    assert load_policy(job / "best.pt")(torch.zeros(4).numpy()).shape == (2,), "best.pt is whole"
    record("SIGKILL of the worker (random moment)", runs=draws.count("random"),
           lost="at most the iteration in flight" if lost_total else None)
    record("SIGKILL inside a checkpoint write", runs=draws.count("checkpoint"), lost="at most the iteration in flight")
    record("SIGKILL inside an evaluation (in training)", runs=draws.count("evaluate"), lost="at most the iteration in flight")


def trained(tmp_path, n=3):
    job = tmp_path / "job"
    run_training(PointMassEnv, CFG, Budget(iterations=n), job)
    return job


DAMAGE = {
    "truncated": lambda p: p.write_bytes(p.read_bytes()[: max(1, p.stat().st_size // 3)]),
    "zero-length": lambda p: p.write_bytes(b""),
    "garbage": lambda p: p.write_bytes(os.urandom(max(64, p.stat().st_size))),
}


@pytest.mark.parametrize("damage", DAMAGE)
def test_a_damaged_checkpoint_falls_back_to_the_previous_one_and_says_so(tmp_path, damage, capfd):
    job = trained(tmp_path)
    DAMAGE[damage](job / "checkpoint.pt")
    res = run_training(PointMassEnv, CFG, Budget(iterations=5), job, resume=True)
    err = capfd.readouterr().err
    assert "warning: " in err and "checkpoint.pt" in err and "checkpoint.prev.pt (iteration 2" in err, err
    assert "previous checkpoint" in read_status(job)["warning"]
    assert res.iteration == 5 and iterations(job) == [1, 2, 3, 4, 5], "iteration 3 is trained again, logged once"
    assert (job / "checkpoint.damaged.pt").exists()
    assert load_checkpoint(job)[0]["iteration"] == 5
    record(f"{damage} checkpoint.pt", lost="the last iteration (trained again)")


def test_both_checkpoints_damaged_is_one_clear_error_and_the_job_is_left_as_it_was(tmp_path):
    job = trained(tmp_path)
    DAMAGE["truncated"](job / "checkpoint.pt")
    DAMAGE["garbage"](job / "checkpoint.prev.pt")
    before = (job / "status.json").read_text()
    with pytest.raises(JobFileError, match=r"checkpoint.pt: the checkpoint is damaged .*\(checkpoint.prev.pt: .*start a new job"):
        run_training(PointMassEnv, CFG, Budget(iterations=5), job, resume=True)
    assert (job / "status.json").read_text() == before
    record("checkpoint.pt and checkpoint.prev.pt damaged", survived=0, lost="the job (reported in one line)")


@pytest.mark.parametrize("damage", DAMAGE)
def test_a_damaged_status_json_is_reported_and_rewritten_on_resume(tmp_path, damage):
    job = trained(tmp_path)
    DAMAGE[damage](job / "status.json")
    with pytest.raises(JobFileError, match="status.json"):
        read_status(job)
    res = run_training(PointMassEnv, CFG, Budget(iterations=4), job, resume=True)
    status = read_status(job)
    assert res.iteration == 4 and status["state"] == "done" and iterations(job) == [1, 2, 3, 4]
    record(f"{damage} status.json", lost="its timestamps (created_at)")


@pytest.mark.parametrize("damage", DAMAGE)
def test_a_damaged_progress_log_never_stops_a_resume(tmp_path, damage):
    job = trained(tmp_path)
    DAMAGE[damage](job / "progress.jsonl")
    res = run_training(PointMassEnv, CFG, Budget(iterations=5), job, resume=True)
    its = iterations(job)
    assert res.iteration == 5 and its[-2:] == [4, 5] and its == sorted(set(its)), its
    record(f"{damage} progress.jsonl", lost=f"the damaged lines ({5 - len(its)} of 3 here)" if len(its) < 5 else None)


@pytest.mark.parametrize("damage", DAMAGE)
def test_a_damaged_config_json_is_one_error_line_naming_it(tmp_path, damage, capsys):
    job = tmp_path / "job"
    job.mkdir()
    (job / "config.json").write_text(json.dumps({"clip": "walk.bvh", "env": {"num_envs": 2}}, indent=2))
    DAMAGE[damage](job / "config.json")
    assert cli.main(["train", "--job-dir", str(job), "--resume", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {job / 'config.json'}") and err.count("\n") == 1, err
    assert sorted(p.name for p in job.iterdir()) == ["config.json"], "nothing written"
    record(f"{damage} config.json", survived=1, lost="the job's settings (reported; the job is left as it was)")


class DiskFills:
    """torch.save that writes part of the file, then fails as a full disk (or a read-only
    file system) does, from the `after`-th checkpoint on."""

    def __init__(self, code, after):
        self.code, self.after, self.calls, self.save = code, after, 0, torch.save

    def __call__(self, obj, f):
        self.calls += 1
        if self.calls < self.after:
            return self.save(obj, f)
        f.write(b"PK\x03\x04 partial")
        raise OSError(self.code, os.strerror(self.code))


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS])
def test_a_full_disk_or_read_only_folder_fails_the_job_cleanly_keeping_the_last_good_files(tmp_path, monkeypatch, code):
    job = tmp_path / "job"
    monkeypatch.setattr(torch, "save", DiskFills(code, after=4))  # the start + iterations 1, 2 go through
    with pytest.raises(OSError) as e:
        run_training(PointMassEnv, CFG, Budget(iterations=10), job)
    assert e.value.errno == code
    status = read_status(job)
    assert status["state"] == "failed" and os.strerror(code) in status["error"]
    assert load_checkpoint(job)[0]["iteration"] == 2 and iterations(job) == [1, 2, 3]
    assert not list(job.glob(".tmp-*")), "no partial file left behind"
    monkeypatch.undo()
    res = run_training(PointMassEnv, CFG, Budget(iterations=4), job, resume=True)
    assert iterations(job) == [1, 2, 3, 4] and res.state == "done"
    record(f"{os.strerror(code)} while a checkpoint is written", lost="the iteration in flight")


@pytest.mark.parametrize("how", ["renamed", "deleted"])
def test_the_job_folder_renamed_or_deleted_under_a_running_worker(tmp_path, how, zygote):
    job = tmp_path / "job"
    worker = zygote.start(job)
    wait_for(lambda: len(read_progress(job)) >= 2, worker)
    moved = tmp_path / "moved"
    if how == "renamed":
        job.rename(moved)
    else:
        while job.exists():  # the worker may be writing a temp file in it right now
            shutil.rmtree(job, ignore_errors=True)
    worker.wait_gone()  # it must stop: its folder is gone
    err = worker.stderr().strip().splitlines()
    assert err and ("FileNotFoundError" in err[-1] or "No such file" in err[-1]), err[-3:]
    assert not job.exists() or how == "deleted" and not any(job.glob("*.pt"))
    if how == "renamed":  # the folder, where it went, is a whole job that resumes
        last = load_checkpoint(moved)[0]["iteration"]
        res = run_training(PointMassEnv, CFG, Budget(iterations=last + 1), moved, resume=True)
        assert iterations(moved) == list(range(1, last + 2)) and res.state == "done"
    record(f"job folder {how} while the worker runs", lost=None if how == "renamed" else "the job (the user deleted it)")
