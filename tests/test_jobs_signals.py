"""A real worker process on the toy env: SIGTERM stops it cleanly, SIGKILL loses at most
the iteration in flight, and both resume with consistent numbering."""
import os
import pathlib
import signal
import subprocess
import sys
import time

from core.jobs import Budget, load_checkpoint, pid_alive, read_progress, read_status, run_training
from core.ppo import ppo_config
from toy_env import TOY_PPO, PointMassEnv

ROOT = pathlib.Path(__file__).resolve().parents[1]
CFG = ppo_config("fast", **TOY_PPO)
# step_delay slows an iteration to ~0.15 s so the signal lands while the job is busy.
WORKER = f"""
import sys
sys.path[:0] = [{str(ROOT)!r}, {str(ROOT / 'tests')!r}]
from toy_env import PointMassEnv, TOY_PPO
from core.jobs import Budget, run_training
from core.ppo import ppo_config
run_training(lambda: PointMassEnv(step_delay=0.004), ppo_config("fast", **TOY_PPO),
             Budget(iterations=1000), sys.argv[1])
"""


def start_worker(job_dir, min_lines):
    proc = subprocess.Popen([sys.executable, "-c", WORKER, str(job_dir)], cwd=ROOT)
    deadline = time.monotonic() + 60
    while len(read_progress(job_dir)) < min_lines:
        assert proc.poll() is None, "worker exited early"
        assert time.monotonic() < deadline, "worker made no progress"
        time.sleep(0.05)
    return proc


def assert_consistent(job_dir, last):
    recs = read_progress(job_dir)
    assert [r["iteration"] for r in recs] == list(range(1, last + 1))
    assert [r["samples"] for r in recs] == [512 * i for i in range(1, last + 1)]
    walls = [r["wall_s"] for r in recs]
    assert walls == sorted(walls)


def test_sigterm_cancels_cleanly_then_resume_finishes(tmp_path):
    proc = start_worker(tmp_path, 2)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 0
    status = read_status(tmp_path)
    assert status["state"] == "cancelled" and status["stopped_by_signal"] == signal.SIGTERM
    meta, _, _ = load_checkpoint(tmp_path)
    k = meta["iteration"]
    assert k >= 2 and len(read_progress(tmp_path)) == k  # nothing lost, nothing extra
    assert (tmp_path / "policy.pt").exists()
    res = run_training(PointMassEnv, CFG, Budget(iterations=k + 3), tmp_path, resume=True)
    assert (res.state, res.iteration, res.samples) == ("done", k + 3, 512 * (k + 3))
    assert read_status(tmp_path)["state"] == "done"
    assert_consistent(tmp_path, k + 3)


def test_sigkill_then_resume_loses_at_most_one_iteration(tmp_path):
    proc = start_worker(tmp_path, 3)
    proc.kill()
    proc.wait(timeout=30)
    status = read_status(tmp_path)
    assert status["state"] == "running" and not pid_alive(status["pid"])  # stale: the worker died
    lines = len(read_progress(tmp_path))
    c = load_checkpoint(tmp_path)[0]["iteration"]
    assert lines - 1 <= c <= lines
    res = run_training(PointMassEnv, CFG, Budget(iterations=c + 2), tmp_path, resume=True)
    assert res.iteration == c + 2 and read_status(tmp_path)["state"] == "done"
    assert read_status(tmp_path)["pid"] == os.getpid()
    assert_consistent(tmp_path, c + 2)
