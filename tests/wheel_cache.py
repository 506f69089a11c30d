"""Test setup for the install tests: a Python 3.13 base and a local folder of real wheels.

The wheels (numpy, mujoco and their dependencies, for one Python) are fetched once from PyPI
with `pip download` into a cache outside the repository (RFC_WHEEL_CACHE, default
~/.cache/rfc_blender_wheels/cpXY); the tests then install from it with no network. torch is
left out: its Linux wheels (CUDA on PyPI) are far too large to fetch for a test.
"""
import glob
import os
import pathlib
import shutil
import subprocess
import sys

CACHE = pathlib.Path(os.environ.get("RFC_WHEEL_CACHE") or "~/.cache/rfc_blender_wheels").expanduser()


def python313():
    """A Python 3.13 interpreter: RFC_PYTHON313, pyenv's 3.13, or python3.13 on PATH (fails if none)."""
    roots = [os.environ.get("PYENV_ROOT") or os.path.expanduser("~/.pyenv")]
    candidates = [os.environ.get("RFC_PYTHON313", "")]
    candidates += sorted(glob.glob(os.path.join(roots[0], "versions", "3.13*", "bin", "python3.13")), reverse=True)
    candidates.append(shutil.which("python3.13") or "")
    for python in filter(None, candidates):
        try:
            proc = subprocess.run([python, "-c", "import sys; print(sys.version_info[:2] == (3, 13))"],
                                  capture_output=True, text=True, timeout=60)
        except OSError:  # not there (a name on no PATH)
            continue
        if proc.stdout.strip() == "True":
            return python
    raise AssertionError("needs a Python 3.13 (pyenv install 3.13, or set RFC_PYTHON313)")


def wheels(version, requirements):
    """The cache folder holding wheels of `requirements` (and dependencies) for Python `version`.

    Downloads what is missing (the only network use); a stamp file names what is complete.
    """
    folder = CACHE / f"cp{version[0]}{version[1]}"
    stamp = folder / (".complete-" + "_".join(sorted(requirements)).replace("=", ""))
    if stamp.exists():
        return folder
    folder.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "pip", "download", "--disable-pip-version-check", "--only-binary=:all:",
           "--python-version", f"{version[0]}.{version[1]}", "--dest", str(folder), *requirements]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"fetching test wheels failed: {proc.stdout[-2000:]}{proc.stderr[-2000:]}"
    stamp.touch()
    return folder
