"""Strict dataclass configs: build from a dict, turn back into one, hash for checkpoints.

Every config dataclass of the project (env, reward, PPO, humanoid, CVAE, job) goes through
`from_dict`, so an unknown or misspelt key is an error that names the key, never a silently
ignored setting. Nested dataclass fields are built recursively; tuple fields accept JSON lists.

    cfg = from_dict(PPOConfig, {"gamma": 0.9, "policy_hidden": [64, 64]})
    d = to_dict(cfg)                    # plain JSON-able dict (tuples become lists)
    h = config_hash(cfg, exclude={"num_threads"})
"""
import dataclasses
import hashlib
import json
import types
import typing

from .config_limits import DEFAULT, limit


class ConfigError(ValueError):
    """A config dict that does not match its dataclass (unknown key, wrong type)."""


def from_dict(cls, d, where=None):
    """Build dataclass `cls` from mapping `d`; unknown keys raise ConfigError naming them.

    `where` is a prefix for messages (e.g. "ppo" -> "ppo.gamma"); nested dataclasses get
    "ppo.sub.key". Missing keys take the dataclass defaults.
    """
    where = where or cls.__name__
    if isinstance(d, cls):
        return d
    if not isinstance(d, dict):
        raise ConfigError(f"{where}: expected a mapping of settings, got {type(d).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(d) - set(fields))
    if unknown:
        raise ConfigError(
            f"{where}: unknown setting(s) {', '.join(repr(k) for k in unknown)}; "
            f"known settings are: {', '.join(sorted(fields))}"
        )
    hints = typing.get_type_hints(cls)
    kwargs = {k: _convert(hints.get(k), v, f"{where}.{k}", limit(cls.__name__, k)) for k, v in d.items()}
    return cls(**kwargs)


def _convert(tp, value, where, rng=DEFAULT):
    """Check and coerce a JSON value to the annotated type: lists -> tuples, dicts -> nested
    dataclasses, int -> float; int/float/str/bool must match, and numbers lie in `rng`
    (config_limits; ConfigError naming the key and what is allowed). Other annotations pass
    through for the dataclass's own checks."""
    if tp is None:
        return value
    if dataclasses.is_dataclass(tp) and isinstance(value, dict):
        return from_dict(tp, value, where)
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        if len(args) == 1:
            return _convert(args[0], value, where, rng)
        return value
    if tp is tuple or origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{where}[{i}]", rng) for i, v in enumerate(value))
        return tuple(value)
    if tp in (int, float):
        # bool is an int in Python, but `"epochs": true` is a mistake, not 1
        numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not numeric or (tp is int and not isinstance(value, int)):
            raise ConfigError(f"{where}: expected {tp.__name__} ({rng.describe(tp is int)}), got {value!r}")
        if not rng.allows(value):
            raise ConfigError(f"{where}: {value!r} is out of range; allowed: {rng.describe(tp is int)}")
        return float(value) if tp is float else value
    if tp in (str, bool) and not isinstance(value, tp):
        raise ConfigError(f"{where}: expected {'true or false' if tp is bool else 'a string'}, got {value!r}")
    return value


def to_dict(cfg):
    """Plain, JSON-able dict of a dataclass config or a dict holding some (recursive;
    tuples become lists)."""
    def plain(v):
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v
    return plain(cfg)


def config_hash(cfg, exclude=()):
    """Short sha256 of the canonical JSON of `cfg` (dataclass or dict), minus top-level
    keys in `exclude` (settings that do not change results, e.g. thread counts)."""
    d = {k: v for k, v in to_dict(cfg).items() if k not in set(exclude)}
    blob = json.dumps(d, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
