"""One worker at a time per job directory: an exclusive lock on JOB/worker.lock.

Two Blender sessions looking at the same job may both press Resume, or a user may start
`--resume` by hand while the add-on's worker still runs; two workers appending to one
progress.jsonl and replacing each other's checkpoints would corrupt the job. The second
one gets JobBusyError (naming the pid that holds the job) before it touches anything.
The lock is an OS file lock (flock; msvcrt on Windows): a killed worker's lock goes with
its process, so a stale lock never blocks a resume.
"""
import os
import pathlib

from ..errors import JobBusyError

LOCK = "worker.lock"


_held = set()
"""Lock files this process holds: taking one again is a no-op (the train command locks
before it writes the job's files, then run_training locks again)."""


class JobLock:
    """with JobLock(job_dir): ...  -- JobBusyError if another process holds the job."""

    def __init__(self, job_dir):
        self.path = pathlib.Path(job_dir).resolve() / LOCK
        self.fd = None

    def __enter__(self):
        if self.path in _held:
            return self
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            _lock(fd)
        except OSError:
            holder = os.read(fd, 64).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise JobBusyError(f"{self.path.parent}: another worker (pid {holder}) is training this job; "
                               "wait for it to end or cancel it first") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self.fd = fd
        _held.add(self.path)
        return self

    def __exit__(self, *exc):
        if self.fd is not None:
            _held.discard(self.path)
            os.close(self.fd)  # closing releases the lock
            self.fd = None
        return False


if os.name == "nt":
    import msvcrt

    def _lock(fd):
        msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
else:
    import fcntl

    def _lock(fd):
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
