"""The job directory's file names and atomic writes (temp file in the same dir + os.replace).

A reader (the add-on, polling) sees either the old or the new complete file, never a torn
one; a killed writer leaves at most a stray `.tmp-*` file, which is ignored.
"""
import json
import os
import pathlib
import tempfile

STATUS = "status.json"
PROGRESS = "progress.jsonl"
CHECKPOINT = "checkpoint.pt"
CHECKPOINT_META = "checkpoint.json"
POLICY = "policy.pt"
POLICY_META = "policy.json"
BEST = "best.pt"
"""The best policy evaluated while training (policy.pt's format): what Bake uses."""
BEST_META = "best.json"
"""best.pt's evaluation record (one line of evals.jsonl)."""
EVALS = "evals.jsonl"
"""One line per evaluation made while training (core.jobs.evals)."""


def atomic_write(path, write_fn, mode="wb"):
    """Write `path` atomically; write_fn(fileobj) writes the content."""
    path = pathlib.Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".tmp-{path.name}-", dir=path.parent)
    try:
        with os.fdopen(fd, mode) as f:
            write_fn(f)
            f.flush()
            os.fsync(f.fileno())  # content on disk before the rename makes it visible
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_json(path, obj):
    """Atomically write `obj` as indented JSON (NaN/inf are rejected: they are not JSON)."""
    text = json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n"
    atomic_write(path, lambda f: f.write(text), mode="w")


def read_json(path, default=None):
    """Parsed JSON of `path`, or `default` when the file does not exist."""
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        return default
