"""`status.json`: the job's state machine, as the add-on polls it.

    queued -> running -> done | cancelled | failed     (running again after a resume)

Fields: state, pid, error (message or None), traceback (failed only), created_at,
started_at, updated_at, finished_at (ISO 8601 UTC), iteration, samples (last completed).
`updated_at` is refreshed every iteration, so a stale `running` with a dead pid means the
worker was killed (see `pid_alive`).
"""
import datetime
import os
import pathlib

from ..errors import JobFileError
from .files import STATUS, read_json, write_json

QUEUED, RUNNING, DONE, CANCELLED, FAILED = "queued", "running", "done", "cancelled", "failed"
STATES = (QUEUED, RUNNING, DONE, CANCELLED, FAILED)
FINAL_STATES = (DONE, CANCELLED, FAILED)


def now_iso():
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


def read_status(job_dir):
    """The parsed status.json, or None when the job has none yet (JobFileError when damaged)."""
    return read_json(pathlib.Path(job_dir) / STATUS)


def write_status(job_dir, state, **fields):
    """Atomically set the state (and any fields) keeping the other fields; returns the dict.

    Entering `running` records pid and started_at and clears error/finished_at; entering a
    final state records finished_at.
    """
    if state not in STATES:
        raise ValueError(f"unknown job state {state!r}; one of {STATES}")
    path = pathlib.Path(job_dir) / STATUS
    try:
        status = read_json(path, default={}) or {}
    except JobFileError as e:  # a damaged status.json is replaced, and the replacement says so
        status = {"warning": f"{e}; rewritten"}
    t = now_iso()
    status.setdefault("created_at", t)
    if state == RUNNING and status.get("state") != RUNNING:
        status.update(pid=os.getpid(), started_at=t, finished_at=None, error=None, traceback=None)
    if state in FINAL_STATES:
        status["finished_at"] = t
    status.setdefault("error", None)
    status.update(fields, state=state, updated_at=t)
    write_json(path, status)
    return status


def write_final_status(job_dir, state, **fields):
    """write_status for a job that is failing: when the folder cannot be written (deleted,
    renamed, read-only, full) the status is not recorded, and the error that is being
    raised is the one the user sees, not this one."""
    try:
        return write_status(job_dir, state, **fields)
    except OSError:
        return None


def pid_alive(pid):
    """Whether a process with this pid exists on this machine (for stale `running` states)."""
    if not pid:
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
