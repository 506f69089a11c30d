"""The job directory's file names, and its atomic writes (core.atomic: temp file + os.replace).

A reader (the add-on, polling) sees either the old or the new complete file, never a torn
one; a killed writer leaves at most a stray `.tmp-*` file, which is ignored.
"""
import json

from ..atomic import atomic_write  # noqa: F401 (here since the job files were its first users)
from ..errors import JobFileError

STATUS = "status.json"
PROGRESS = "progress.jsonl"
CHECKPOINT = "checkpoint.pt"
CHECKPOINT_META = "checkpoint.json"
CHECKPOINT_PREV = "checkpoint.prev.pt"
"""The checkpoint before the last one: what a resume falls back to when checkpoint.pt is damaged."""
CHECKPOINT_BAD = "checkpoint.damaged.pt"
"""A damaged checkpoint.pt set aside by a resume that fell back (kept for inspection)."""
POLICY = "policy.pt"
POLICY_META = "policy.json"
BEST = "best.pt"
"""The best policy evaluated while training (policy.pt's format): what Bake uses."""
BEST_META = "best.json"
"""best.pt's evaluation record (one line of evals.jsonl)."""
EVALS = "evals.jsonl"
"""One line per evaluation made while training (core.jobs.evals)."""


def write_json(path, obj):
    """Atomically write `obj` as indented JSON (NaN/inf are rejected: they are not JSON)."""
    text = json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n"
    atomic_write(path, lambda f: f.write(text), mode="w")


def read_json(path, default=None):
    """Parsed JSON of `path`, or `default` when the file does not exist; JobFileError naming
    the file and line when it is empty, cut short or not JSON."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except FileNotFoundError:
        return default
    if not data.strip():
        raise JobFileError(path, "the file is empty")
    try:
        return json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise JobFileError(path, f"not text (byte {e.start} is not UTF-8)") from None
    except json.JSONDecodeError as e:
        raise JobFileError(path, f"not valid JSON ({e.msg}, column {e.colno})", line=e.lineno) from None
