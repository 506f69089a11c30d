"""`progress.jsonl`: one JSON object per completed iteration, appended as it completes.

Each line: iteration (1-based), samples (cumulative), wall_s (training seconds across
resumes), time (unix), imitation_return (mean return of the episodes that finished this
iteration, without the residual-force term; the plain return when the env gives no split),
return, episode_len, episodes, reward_mean, residual_force_mean, unstable, steps_per_s,
eta_s, rollout_s, update_s, policy_loss, value_loss, approx_kl, clip_frac, policy_lr, and terms
{name: mean per step}. Values that do not exist this iteration are null.
"""
import json
import math
import os
import pathlib

from .files import PROGRESS, atomic_write


def _clean(v):
    """NaN/inf are not JSON: write them as null."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    return v


def append_progress(job_dir, record):
    """Append one record as a single line (one write call, so a reader sees whole lines)."""
    line = json.dumps(_clean(record), sort_keys=True, allow_nan=False) + "\n"
    with open(pathlib.Path(job_dir) / PROGRESS, "a") as f:
        f.write(line)


def read_progress(job_dir, name=PROGRESS):
    """All complete records of a JSON-lines file of the job (progress.jsonl by default). A
    torn last line from a killed writer is skipped, and so is a damaged line anywhere (a
    disk error, a copy cut short): the records after it are still read, and a resume's
    rewrite of the file (truncate_progress) drops it."""
    path = pathlib.Path(job_dir) / name
    if not path.exists():
        return []
    out = []
    with open(path, errors="replace") as f:
        for line in f:
            if not line.endswith("\n"):
                break
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(rec, dict) and isinstance(rec.get("iteration"), int):
                out.append(rec)
    return out


def truncate_progress(job_dir, last_iteration, name=PROGRESS):
    """Keep only records with iteration <= last_iteration (on resume: drop the lines of
    iterations that completed after the checkpoint that is being resumed from); name: which
    JSON-lines file of the job (progress.jsonl by default)."""
    path = pathlib.Path(job_dir) / name
    if not path.exists():
        return
    keep = [r for r in read_progress(job_dir, name) if r.get("iteration", 0) <= last_iteration]
    text = "".join(json.dumps(r, sort_keys=True) + "\n" for r in keep)
    atomic_write(path, lambda f: f.write(text), mode="w")


def clear_progress(job_dir):
    try:
        os.unlink(pathlib.Path(job_dir) / PROGRESS)
    except FileNotFoundError:
        pass
