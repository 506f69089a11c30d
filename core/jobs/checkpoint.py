"""Checkpoints and the final policy: state_dicts + JSON metadata, written atomically.

    checkpoint.pt    {"format", "meta", "ppo": PPO.state_dict(), "env": env.state_dict()}
    checkpoint.json  the same "meta", for people and the add-on (the .pt copy is authoritative)
    policy.pt        {"format", "meta", "policy", "normalizer"}: what test time needs
    policy.json      its "meta": obs_dim, act_dim, hidden, activation, log_std, iteration, ...

Everything is tensors, numbers, strings, lists and dicts, loaded with
torch.load(..., weights_only=True); numpy arrays in an env's state_dict are stored as
tensors and handed back as numpy arrays. Nothing is pickled.
"""
import pathlib

import numpy as np
import torch

from ..ppo.inference import InferencePolicy
from .files import BEST, CHECKPOINT, CHECKPOINT_META, POLICY, POLICY_META, atomic_write, write_json

FORMAT = 1


def _to_safe(x):
    """numpy -> torch (recursively), so weights_only loading accepts it."""
    if isinstance(x, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(x))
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
    """Write checkpoint.pt then checkpoint.json, each atomically. `meta` must be JSON-able
    (iteration, samples, elapsed_s, config_hash, ...)."""
    job_dir = pathlib.Path(job_dir)
    env_state = env.state_dict() if hasattr(env, "state_dict") else {}
    _save_pt(job_dir / CHECKPOINT, {"format": FORMAT, "meta": dict(meta), "ppo": ppo.state_dict(),
                                    "env": _to_safe(env_state)})
    write_json(job_dir / CHECKPOINT_META, dict(meta, format=FORMAT))


def has_checkpoint(job_dir):
    return (pathlib.Path(job_dir) / CHECKPOINT).exists()


def load_checkpoint(job_dir):
    """-> (meta dict, ppo state dict, env state dict with numpy arrays)."""
    path = pathlib.Path(job_dir) / CHECKPOINT
    d = torch.load(path, weights_only=True, map_location="cpu")
    if d.get("format") != FORMAT:
        raise ValueError(f"{path}: checkpoint format {d.get('format')!r}, this version reads {FORMAT}")
    return d["meta"], d["ppo"], _to_numpy(d["env"])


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


def read_policy_meta(path):
    """The meta dict stored in a policy file (iteration, samples, sizes, ...)."""
    return torch.load(path, weights_only=True, map_location="cpu").get("meta", {})


def load_policy(path):
    """InferencePolicy from a job directory or a policy.pt path: pol(obs) -> mean action."""
    path = pathlib.Path(path)
    if path.is_dir():
        path = path / POLICY
    d = torch.load(path, weights_only=True, map_location="cpu")
    if d.get("format") != FORMAT:
        raise ValueError(f"{path}: policy format {d.get('format')!r}, this version reads {FORMAT}")
    pol = InferencePolicy(d["meta"])
    pol.load_state_dict({"policy": d["policy"], "normalizer": d["normalizer"]})
    return pol
