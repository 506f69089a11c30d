"""A generated sweep over every numeric setting of every config dataclass of `core`: 0,
negative, NaN, inf, huge and wrong types end in a ConfigError naming the setting and what is
allowed (or are accepted, when the setting's range allows them), and through the CLI in
`error: ...` with nothing written. New config classes and settings are found, not listed."""
import dataclasses
import importlib
import inspect
import json
import math
import pathlib
import typing

import pytest

import core
from core import cli
from core.config_limits import limit
from core.config_util import ConfigError, from_dict
from faults import record


def config_classes():
    """Every dataclass of core named *Config, and Budget: the classes user settings go through."""
    found = {}
    root = pathlib.Path(core.__file__).parent
    for path in sorted(root.rglob("*.py")):  # not pkgutil: core/envs is a namespace package
        name = ".".join(("core",) + path.relative_to(root).with_suffix("").parts).removesuffix(".__init__")
        if name.endswith("__main__"):
            continue
        mod = importlib.import_module(name)
        for name, obj in vars(mod).items():
            if (inspect.isclass(obj) and dataclasses.is_dataclass(obj) and obj.__module__ == mod.__name__
                    and (name.endswith("Config") or name == "Budget")):
                found[name] = obj
    return [found[k] for k in sorted(found)]


def numeric_kind(tp):
    """(int | float, wrapped in a tuple?) of an annotation, or None for a non-numeric one."""
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if typing.get_origin(tp) is tuple and len(args) == 2 and args[1] is Ellipsis:
        return (args[0], True) if args[0] in (int, float) else None
    if len(args) == 1 and typing.get_origin(tp) is not tuple:
        tp = args[0]
    return (tp, False) if tp in (int, float) else None


def numeric_fields():
    out = []
    for cls in config_classes():
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            kind = numeric_kind(hints[f.name])
            if kind and f.init:
                out.append((cls, f.name, *kind))
    return out


BAD_ALWAYS = [math.nan, math.inf, -math.inf, 1e300, 10**30, "x", True, [1], {"a": 1}]
MAYBE = [0, -1, -1.5, 0.5]


def base_settings(cls):
    """Settings that make `cls` valid on its own (Budget needs one limit)."""
    return {"iterations": 1} if cls.__name__ == "Budget" else {}


def test_the_sweep_finds_the_config_classes_and_every_default_is_allowed():
    names = {c.__name__ for c in config_classes()}
    assert {"EnvConfig", "RewardConfig", "PPOConfig", "Budget", "HumanoidConfig", "SamplerConfig",
            "RepairConfig", "CVAEConfig", "DataConfig"} <= names
    fields = numeric_fields()
    assert len(fields) > 80
    for cls, name, tp, wrapped in fields:
        default = next(f for f in dataclasses.fields(cls) if f.name == name).default
        for v in (default if wrapped else (default,)):
            if isinstance(v, (int, float)) and v is not None:
                assert limit(cls.__name__, name).allows(v), f"{cls.__name__}.{name} = {v} is outside its range: " \
                                                             "list the setting in core/config_limits.py"


@pytest.mark.parametrize("cls,name,tp,wrapped", numeric_fields(), ids=lambda x: getattr(x, "__name__", str(x)))
def test_every_numeric_setting_refuses_bad_values_with_a_message_naming_it(cls, name, tp, wrapped):
    rng = limit(cls.__name__, name)
    refused = 0
    for value in BAD_ALWAYS + MAYBE:
        given = [value] if wrapped else value
        numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
        ok = numeric and rng.allows(value) and (tp is float or isinstance(value, int))
        try:
            from_dict(cls, {**base_settings(cls), name: given}, "cfg")
        except ConfigError as e:
            if ok and name in str(e) and "allowed" not in str(e) and "expected" not in str(e):
                continue  # a check of the dataclass itself across settings (e.g. minibatch vs batch)
            assert not ok, f"{cls.__name__}.{name} = {value!r} is allowed by its range but refused: {e}"
            assert f"cfg.{name}" in str(e), str(e)
            assert "allowed" in str(e) or "expected" in str(e), str(e)
            refused += 1
        else:
            assert ok, f"{cls.__name__}.{name} = {value!r} was accepted"
    assert refused >= len(BAD_ALWAYS)
    record("bad value of a config setting (sweep)", runs=len(BAD_ALWAYS) + len(MAYBE), survived=len(BAD_ALWAYS) + len(MAYBE))


def test_policy_fps_zero_is_a_config_error_not_a_division_by_zero():
    with pytest.raises(ConfigError, match=r"env.policy_fps: 0 is out of range; allowed: a positive number \(> 0\), at most 10000"):
        from_dict(core.envs.config.EnvConfig, {"policy_fps": 0}, "env")


def job_sections():
    """{section: config class name} of a training job config: every dataclass-typed field of
    core.training.Job (a section added later is swept too), plus reward and ppo (built from presets)."""
    from core.training import Job

    hints = typing.get_type_hints(Job)
    found = {f.name: hints[f.name].__name__ for f in dataclasses.fields(Job) if dataclasses.is_dataclass(hints[f.name])}
    return {**found, "reward": "RewardConfig", "ppo": "PPOConfig"}


def test_bad_settings_in_a_job_config_end_in_one_error_line_and_write_nothing(tmp_path, capsys):
    """Through `python -m core train CONFIG --job-dir DIR` (in this process, for speed): every
    numeric setting of every section, NaN / negative / a string."""
    by_name = {c.__name__: c for c in config_classes()}
    runs = 0
    sections = job_sections()
    assert {"env", "budget", "humanoid", "sampler", "repair"} <= set(sections)
    for section, cls_name in sections.items():
        cls = by_name[cls_name]
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            kind = numeric_kind(hints[f.name])
            if not kind:
                continue
            for value in ("NaN", -1e12, "x"):
                raw = {"clip": "walk.bvh", section: {**base_settings(cls), f.name: [value] if kind[1] else value}}
                cfg = tmp_path / "job.json"
                cfg.write_text(json.dumps(raw).replace('"NaN"', "NaN"))  # Python's json reads NaN
                job_dir = tmp_path / "job"
                assert cli.main(["train", str(cfg), "--job-dir", str(job_dir), "--quiet"]) == 1
                err = capsys.readouterr().err
                assert err.startswith("error: ") and err.count("\n") == 1, err
                assert f.name in err and ("allowed" in err or "expected" in err), err
                assert not job_dir.exists(), "a refused config must leave nothing behind"
                runs += 1
    record("bad value of a job config setting (CLI)", runs=runs, survived=runs)


def batch_number_flags():
    """(command, flag, int | float) of every number flag of every batch.py command."""
    from rfc_blender import batch

    p = batch.parser()
    out = []
    for name, sub in p._subparsers._group_actions[0].choices.items():
        for action in sub._actions:
            if getattr(action.type, "__name__", "") in ("int", "float") and action.option_strings:
                out.append((name, action.option_strings[0], action.type.__name__))
    return p, out


def test_every_number_flag_of_batch_py_refuses_bad_values_naming_the_flag(capsys):
    p, flags = batch_number_flags()
    assert len(flags) >= 25 and ("bake-crowd", "--count", "int") in flags and ("import", "--scale", "float") in flags
    needs = {"bake-crowd": ["--count", "3"]}  # a required flag of its own
    runs = 0
    for command, flag, kind in flags:
        for bad in ("nan", "inf", "-inf", "1e300", "-1", "x", "1.5" if kind == "int" else "1,5"):
            base = [command, *(needs.get(command, []) if flag != "--count" else [])]
            try:
                p.parse_args(base + [flag, bad])
            except SystemExit as e:
                assert e.code == 2
                err = capsys.readouterr().err.strip().splitlines()[-1]
                assert f"argument {flag}" in err and ("allowed" in err or "expected" in err), err
                runs += 1
            else:
                pytest.fail(f"batch.py {command} {flag} {bad} was accepted")
    record("bad value of a batch.py number flag", runs=runs, survived=runs)
