"""Command line of the engine: `python -m core SUBCOMMAND ...`.

Subcommands are a registry of modules: every module in `core/commands/` (not starting with
'_') is one subcommand and exposes

    add_parser(subparsers)   # subparsers.add_parser(NAME, help=...) and its arguments
    run(args) -> int | None  # the exit status (None = 0)

so a new subcommand is a new file, with no edit here. Keep a command module's top-level
imports light (numpy at most) and import heavy things (torch, mujoco) inside run(), so that
`python -m core inspect` starts fast. Bad input raises MocapFormatError or CommandError;
main() prints their message on stderr and returns 1, without a traceback.
"""
import argparse
import importlib
import os
import pkgutil
import sys

from .config_util import ConfigError
from .errors import JobBusyError, MocapFormatError


class CommandError(Exception):
    """A user-facing failure of a subcommand (bad option combination, missing file...)."""


def command_modules():
    """{name: module} of the subcommands in core/commands, in name order."""
    from . import commands

    names = sorted(m.name for m in pkgutil.iter_modules(commands.__path__) if not m.name.startswith("_"))
    return {name: importlib.import_module(f"{commands.__name__}.{name}") for name in names}


def build_parser():
    parser = argparse.ArgumentParser(prog="python -m core", description="RFC engine: motion capture, humanoid, training.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, module in command_modules().items():
        before = set(sub.choices)
        module.add_parser(sub)
        for added in set(sub.choices) - before:
            sub.choices[added].set_defaults(_run=module.run)
    return parser


def main(argv=None):
    """Parse argv (default sys.argv[1:]), run the subcommand, return the exit status."""
    args = build_parser().parse_args(argv)
    try:
        status = args._run(args)
    except (MocapFormatError, CommandError, ConfigError, JobBusyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # stdout closed early (`... | head`): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:  # e.g. an output path that cannot be written
        print(f"error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return 1
    return 0 if status is None else int(status)


def default_mocap_dir():
    """../shared/mocap beside the project (or $RFC_MOCAP), or None when it is not there."""
    path = os.environ.get("RFC_MOCAP") or os.path.join(os.path.dirname(__file__), "..", "..", "shared", "mocap")
    return os.path.normpath(path) if os.path.isdir(path) else None
