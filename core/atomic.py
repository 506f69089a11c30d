"""Atomic file writes (temp file in the same dir + os.replace), free of torch and mujoco so
that every part of core (core.mocap too) can use them.

A reader sees either the old or the new complete file, never a torn one; a killed writer
leaves at most a stray `.tmp-*` file, which is ignored.
"""
import os
import pathlib
import tempfile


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
