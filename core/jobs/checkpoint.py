"""Checkpoints and the final policy: state_dicts + JSON metadata, written atomically.

    checkpoint.pt    {"format", "meta", "ppo": PPO.state_dict(), "env": env.state_dict()}
    checkpoint.prev.pt  the one before (a hard link to the old file, made before each write)
    checkpoint.json  the same "meta", for people and the add-on (the .pt copy is authoritative)
    policy.pt        {"format", "meta", "policy", "normalizer"}: what test time needs
    policy.json      its "meta": obs_dim, act_dim, hidden, activation, log_std, iteration, ...

Everything is tensors, numbers, strings, lists and dicts, loaded with
torch.load(..., weights_only=True); numpy arrays in an env's state_dict are stored as
tensors and handed back as numpy arrays. Nothing is pickled.

The last two checkpoints are kept and checked when loaded (readable, the expected keys,
finite weights): a checkpoint.pt cut short (a disk that filled up, a copy interrupted),
emptied or overwritten makes a resume fall back to checkpoint.prev.pt and say so
(`load_for_resume`); the damaged file is set aside as checkpoint.damaged.pt.
"""
import os
import pathlib
import shutil

import numpy as np
import torch

from ..errors import JobFileError
from ..ppo.inference import InferencePolicy
from .files import (BEST, CHECKPOINT, CHECKPOINT_BAD, CHECKPOINT_META, CHECKPOINT_PREV, POLICY, POLICY_META,
                    atomic_write, write_json)

FORMAT = 1


def _to_safe(x):
    """numpy -> torch (recursively), so weights_only loading accepts it."""
    if isinstance(x, np.ndarray):
        return torch.from_numpy(np.require(x, requirements=["C", "W"]))  # a read-only array is copied
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, dict):
        return {k: _to_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_to_safe(v) for v in x]
    return x


def _to_numpy(x):
    if isinstance(x, torch.Tensor):
        return x.numpy()
    if isinstance(x, dict):
        return {k: _to_numpy(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_to_numpy(v) for v in x]
    return x


def _save_pt(path, obj):
    atomic_write(path, lambda f: torch.save(obj, f))


def save_checkpoint(job_dir, ppo, env, meta):
    """Write checkpoint.pt then checkpoint.json, each atomically, keeping the previous
    checkpoint.pt as checkpoint.prev.pt. `meta` must be JSON-able (iteration, samples, ...)."""
    job_dir = pathlib.Path(job_dir)
    env_state = env.state_dict() if hasattr(env, "state_dict") else {}
    _keep_previous(job_dir / CHECKPOINT, job_dir / CHECKPOINT_PREV)
    _save_pt(job_dir / CHECKPOINT, {"format": FORMAT, "meta": dict(meta), "ppo": ppo.state_dict(),
                                    "env": _to_safe(env_state)})
    write_json(job_dir / CHECKPOINT_META, dict(meta, format=FORMAT))


def _keep_previous(path, prev):
    """prev := path, atomically, while path stays (a hard link, so no copy and no moment
    without a checkpoint.pt; a copy where the file system has no links)."""
    if not path.exists():
        return
    tmp = prev.with_name(f".tmp-{prev.name}-{os.getpid()}")
    tmp.unlink(missing_ok=True)
    try:
        os.link(path, tmp)
    except OSError:
        shutil.copyfile(path, tmp)
    os.replace(tmp, prev)


def has_checkpoint(job_dir):
    job_dir = pathlib.Path(job_dir)
    return (job_dir / CHECKPOINT).exists() or (job_dir / CHECKPOINT_PREV).exists()


def _read_pt(path, what):
    """torch.load(path) as a dict of the expected `format`, or JobFileError saying what is wrong."""
    try:
        size = os.path.getsize(path)
        if size == 0:
            raise JobFileError(path, f"the {what} is empty (0 bytes)")
        d = torch.load(path, weights_only=True, map_location="cpu")
    except JobFileError:
        raise
    except FileNotFoundError:
        raise JobFileError(path, f"no such {what}") from None
    except Exception as e:  # a torn zip, garbage, a pickle that is not ours: all say "unreadable"
        problem = (str(e).strip().splitlines() or [type(e).__name__])[0].split(". ")[0][:160]
        raise JobFileError(path, f"the {what} is damaged or not one ({size} bytes; {problem})") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        found = d.get("format") if isinstance(d, dict) else type(d).__name__
        raise JobFileError(path, f"{what} format {found!r}, this version reads {FORMAT}")
    return d


def _check_finite(path, state, what):
    for key, value in _tensors(state):
        if value.is_floating_point() and not torch.isfinite(value).all():
            raise JobFileError(path, f"the {what} holds NaN or infinite values ({key})")


def _tensors(x, prefix=""):
    if isinstance(x, torch.Tensor):
        yield prefix, x
    elif isinstance(x, dict):
        for k, v in x.items():
            yield from _tensors(v, f"{prefix}{k}.")


def read_checkpoint(path):
    """(meta, ppo state, env state with numpy arrays) of one checkpoint file, checked:
    readable, its keys there, finite network weights. JobFileError otherwise."""
    d = _read_pt(path, "checkpoint")
    missing = [k for k in ("meta", "ppo", "env") if k not in d]
    if missing:
        raise JobFileError(path, f"the checkpoint lacks {', '.join(missing)}")
    _check_finite(path, {k: d["ppo"].get(k) for k in ("policy", "value")}, "checkpoint")
    return d["meta"], d["ppo"], _to_numpy(d["env"])


def load_checkpoint(job_dir):
    """-> (meta dict, ppo state dict, env state dict with numpy arrays) of the newest good
    checkpoint (checkpoint.pt, else checkpoint.prev.pt). JobFileError when neither is good."""
    return load_for_resume(job_dir, set_aside=False)[0]


def load_for_resume(job_dir, set_aside=True):
    """(checkpoint as load_checkpoint returns it, note): note is None, or the line that says
    checkpoint.pt was damaged and the previous one is used (then, with set_aside, the
    damaged file is renamed checkpoint.damaged.pt so the next save does not keep it as the
    previous one). JobFileError naming both files when neither can be read."""
    job_dir = pathlib.Path(job_dir)
    newest, prev = job_dir / CHECKPOINT, job_dir / CHECKPOINT_PREV
    try:
        return read_checkpoint(newest), None
    except JobFileError as e:
        first = e
    try:
        saved = read_checkpoint(prev)
    except JobFileError as e:
        raise JobFileError(newest, f"{first.problem}; the previous checkpoint cannot be used either "
                                   f"({prev.name}: {e.problem}); start a new job") from None
    if set_aside and newest.exists():
        os.replace(newest, job_dir / CHECKPOINT_BAD)
    meta = saved[0]
    note = (f"{newest}: {first.problem}; resuming from the previous checkpoint, {prev.name} "
            f"(iteration {meta['iteration']}, {meta['samples']} samples)")
    return saved, note


def save_policy(job_dir, ppo, meta=None, name=POLICY, meta_name=POLICY_META):
    """Write the mean-action policy (policy.pt + policy.json, or other names) atomically;
    meta_name None: no JSON beside it. Returns its meta."""
    job_dir = pathlib.Path(job_dir)
    pol = InferencePolicy.from_ppo(ppo)
    meta = dict(pol.meta, **(meta or {}))
    _save_pt(job_dir / name, {"format": FORMAT, "meta": meta, **pol.state_dict()})
    if meta_name:
        write_json(job_dir / meta_name, dict(meta, format=FORMAT))
    return meta


def policy_file(job_dir, which="auto"):
    """(path, 'best' | 'last') of a job's policy to play: 'best' is best.pt (the best one
    evaluated while training), 'last' policy.pt; 'auto' is best when it exists. Raises
    FileNotFoundError naming the job and what is missing."""
    job_dir = pathlib.Path(job_dir)
    if which not in ("auto", "best", "last"):
        raise ValueError(f"which policy: {which!r}; choose auto, best or last")
    best, last = job_dir / BEST, job_dir / POLICY
    if which in ("auto", "best") and best.exists():
        return best, "best"
    if which == "best":
        raise FileNotFoundError(f"{job_dir}: no {BEST} yet (it is written at the job's first evaluation)")
    if last.exists():
        return last, "last"
    raise FileNotFoundError(f"{job_dir}: no {BEST} or {POLICY} (is this a trained job directory?)")



def load_policy(path):
    """InferencePolicy from a job directory or a policy.pt path: pol(obs) -> mean action."""
    path = pathlib.Path(path)
    if path.is_dir():
        path = path / POLICY
    d = _read_pt(path, "policy")
    missing = [k for k in ("meta", "policy", "normalizer") if k not in d]
    if missing:
        raise JobFileError(path, f"the policy lacks {', '.join(missing)}")
    _check_finite(path, d["policy"], "policy")
    pol = InferencePolicy(d["meta"])
    pol.load_state_dict({"policy": d["policy"], "normalizer": d["normalizer"]})
    return pol
