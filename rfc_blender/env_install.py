"""The training environment the add-on installs: which pins for which Python, and the install.

No bpy here: `prefs.py` shows the plan and runs `install` in a thread; tests call it directly.

The environment is a venv made from Blender's own Python (3.11 for Blender 4.2-5.0, 3.13 for
5.1-5.3), so its pins must have wheels for that Python: numpy 1.26.4 has none for 3.13, and a
missing wheel makes pip compile from source for minutes (or fail without a compiler). pip
runs with `--only-binary=:all:`, so such a gap fails at once, naming the package.

On Linux, PyPI's torch is the CUDA build (several GB of nvidia-* wheels); the engine trains on
the CPU, so torch comes from PyTorch's own CPU index there. Windows and macOS get a CPU build
from PyPI already.

The install is atomic: the venv is built in a temporary folder next to the final one and
renamed into place only once every package imports; a failure removes the folder.
"""
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile

CPU_INDEX = "https://download.pytorch.org/whl/cpu"
"""PyTorch's CPU-only wheel index (torch `2.13.0+cpu`; `torch==2.13.0` matches it)."""

TESTED_PYTHONS = ((3, 11), (3, 13))
"""Pythons the pin sets are tested on (Blender 4.2-5.0 and 5.1-5.3); 3.12 has the same wheels as 3.13."""

NUMPY_1, NUMPY_2 = "1.26.4", "2.3.5"
"""numpy 1.26.4 (Blender 4.2-5.0 ship it; wheels for 3.9-3.12) and 2.3.5 (wheels for 3.11-3.14,
inside bpy 5.3's `numpy>=2.2,<3`). The engine's tests pass on both."""

BASE_PINS = {"mujoco": "3.3.7", "torch": "2.13.0"}
"""mujoco 3.3.7 has wheels for 3.10-3.13, torch 2.13.0 for 3.10-3.14 (requirements.txt)."""

RAY_PIN = {"ray": "2.61.0"}
"""The optional Ray extra (requirements-ray.txt), installed when a Ray Cluster is set."""


def pins_for(version):
    """The pinned {package: version} for a Python `version` (major, minor); ValueError if untested."""
    version = tuple(version[:2])
    if version < (3, 11) or version > (3, 13):
        raise ValueError(f"Python {version[0]}.{version[1]} has no tested pins (3.11-3.13; mujoco 3.3.7 has no "
                         "wheel past 3.13): set 'Python for Training' to a Python 3.11-3.13 with mujoco and torch")
    return dict(BASE_PINS, numpy=NUMPY_1 if version < (3, 12) else NUMPY_2)


def torch_index(system, machine=""):
    """The index torch comes from: PyTorch's CPU index on Linux (PyPI's is CUDA), else None (PyPI)."""
    return CPU_INDEX if system == "Linux" else None


def base_info(python=None):
    """(version (major, minor), platform.system(), platform.machine()) of the interpreter `python`."""
    if not python or os.path.realpath(python) == os.path.realpath(sys.executable):
        return tuple(sys.version_info[:2]), platform.system(), platform.machine()
    code = "import platform, sys; print(*sys.version_info[:2], platform.system(), platform.machine())"
    out = subprocess.run([python, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    major, minor, system, machine = out.stdout.split()
    return (int(major), int(minor)), system, machine


def plan(version, system, machine="", ray=False):
    """What the install chooses and why: {python, pins {pkg: ver}, torch_index, reasons [lines]}."""
    pins = dict(pins_for(version), **(RAY_PIN if ray else {}))
    index = torch_index(system, machine)
    py = f"{version[0]}.{version[1]}"
    tested = "tested" if tuple(version[:2]) in TESTED_PYTHONS else "not tested, same wheels as 3.13"
    reasons = [f"Python {py} ({tested}): " + ", ".join(f"{m} {v}" for m, v in pins.items())]
    if pins["numpy"] == NUMPY_2:
        reasons.append(f"numpy {NUMPY_2}: numpy {NUMPY_1} has no wheel for Python {py}; the engine is tested on both")
    if index:
        reasons.append(f"torch from PyTorch's CPU index ({index}): PyPI's {system} torch is the CUDA build "
                       "(GBs), training runs on the CPU")
    else:
        reasons.append(f"torch from PyPI: its {system} build is already CPU-only")
    return {"python": py, "pins": pins, "torch_index": index, "reasons": reasons}


# ---------------------------------------------------------------------------- commands

def venv_python(venv):
    """The interpreter inside a virtual environment folder."""
    if os.name == "nt":
        return os.path.join(venv, "Scripts", "python.exe")
    return os.path.join(venv, "bin", "python")


def commands(venv, base_python, packages, wheel_dir="", index=None, dry_run=False):
    """The steps (create the venv, pip install) as argument lists, no shell.

    With `wheel_dir` one pip step installs everything from that folder (--no-index). Else,
    with a torch `index`, torch is installed from it first and the rest from PyPI, so only
    torch and its own dependencies come from PyTorch's index.
    """
    pip = [venv_python(venv), "-m", "pip", "install", "--disable-pip-version-check", "--only-binary=:all:"]
    pip += ["--dry-run"] if dry_run else []
    steps = [[base_python, "-m", "venv", venv]]
    if wheel_dir:
        return steps + [pip + ["--no-index", "--find-links", wheel_dir] + list(packages)]
    torch = [p for p in packages if _name(p) == "torch"] if index else []
    if torch:
        steps.append(pip + ["--index-url", index] + torch)
    rest = [p for p in packages if p not in torch]
    return steps + ([pip + rest] if rest else [])


def _name(requirement):
    """The distribution name of a requirement string ('numpy==1.26.4' -> 'numpy')."""
    return re.split(r"[<>=!~\[; ]", requirement.strip(), maxsplit=1)[0].lower()


def import_names(packages):
    """The modules to import to check `packages` installed ('rfc-tiny==1' -> 'rfc_tiny')."""
    return [_name(p).replace("-", "_") for p in packages]


# ---------------------------------------------------------------------------- errors

def pip_failure(output, packages, python):
    """One line saying which package failed and why, from pip's output."""
    text = output or ""
    failed = _failed_package(text, packages)
    if re.search(r"NewConnectionError|Name or service not known|Temporary failure in name resolution"
                 r"|Network is unreachable|ConnectTimeout|ReadTimeout", text):
        why = "the package index could not be reached (network or Online Access)"
    elif re.search(r"No matching distribution found|Could not find a version that satisfies", text):
        why = f"no wheel of it for Python {python} on this platform"
    elif "No space left on device" in text:
        why = "no space left on the disk"
    elif "do not match the hashes" in text.lower():
        why = "the download was corrupt (hash mismatch)"
    else:
        why = _last_line(text)
    return f"{failed}: {why}" if failed else why


def _failed_package(text, packages):
    """The requirement pip names in its error, else the first of `packages` the text mentions."""
    m = re.search(r"(?:No matching distribution found for|satisfies the requirement) (\S+)", text)
    if m:
        return m.group(1)
    m = re.search(r"Failed to build (\S+)|Building wheel for (\S+)", text)
    if m:
        return m.group(1) or m.group(2)
    for p in packages:
        if _name(p) in text.lower():
            return p
    return ""


def _last_line(text):
    lines = [s.strip() for s in text.strip().splitlines() if s.strip()]
    errors = [s for s in lines if s.startswith("ERROR:") or "Error" in s]
    return (errors or lines or ["no output"])[-1].removeprefix("ERROR: ")


# ---------------------------------------------------------------------------- installing

def _env():
    """The environment for venv and pip: no PYTHONPATH (Blender's or the engine's would shadow pip's)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PIP_NO_INPUT="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    return env


def _relocate(venv, old):
    """Point the venv's text files (pyvenv.cfg, bin/ shebangs, activate) from `old` to `venv`.

    The interpreter finds its prefix from pyvenv.cfg beside it, so `python -m ...` (all the
    add-on uses) works after the rename anyway; this keeps `bin/pip` and `activate` right too.
    """
    bindir = os.path.dirname(venv_python(venv))
    files = [os.path.join(venv, "pyvenv.cfg")] + [os.path.join(bindir, f) for f in os.listdir(bindir)]
    for path in files:
        if os.path.islink(path) or not os.path.isfile(path) or os.path.getsize(path) > 1 << 20:
            continue
        with open(path, "rb") as f:
            data = f.read()
        if old.encode() in data and b"\0" not in data:
            with open(path, "wb") as f:
                f.write(data.replace(old.encode(), venv.encode()))


def _clear_leftovers(parent, name):
    """Remove temporary folders of installs that never finished (Blender closed mid-install)."""
    for entry in os.listdir(parent):
        if entry.startswith((f".{name}-building-", f".{name}-old-")):
            shutil.rmtree(os.path.join(parent, entry), ignore_errors=True)


def install(venv, packages, base_python=None, wheel_dir="", index=None, dry_run=False, timeout=3600, log=None):
    """Build the venv at `venv` with `packages`, atomically; returns (ok, one-line message, log text).

    Built in `<parent>/.<name>-building-*` and renamed to `venv` once the packages import; a
    previous environment there is replaced only then. On failure nothing new is left behind.
    `log` (a list) receives the commands and pip's output as they finish.
    """
    log = [] if log is None else log
    base_python = base_python or sys.executable
    venv = os.path.abspath(venv)
    parent, name = os.path.split(venv)
    os.makedirs(parent, exist_ok=True)
    _clear_leftovers(parent, name)
    tmp = tempfile.mkdtemp(prefix=f".{name}-building-", dir=parent)  # same folder: the final rename is atomic
    try:
        try:
            version = ".".join(map(str, base_info(base_python)[0]))
        except (OSError, subprocess.SubprocessError, ValueError) as e:
            return False, f"Install failed: {base_python} could not run: {e}", ""
        steps = commands(tmp, base_python, packages, wheel_dir, index, dry_run)
        if not dry_run:
            steps.append([venv_python(tmp), "-c", "import " + ", ".join(import_names(packages))])
        for cmd in steps:
            log.append("$ " + " ".join(cmd))
            try:
                proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=_env())
            except (OSError, subprocess.TimeoutExpired) as e:
                what = " ".join(p for p in packages if p in cmd) or " ".join(cmd[1:3])
                return False, f"Install failed: {what}: {e}", "\n".join(log)
            out = (proc.stdout + proc.stderr).strip()
            log.append(out)
            if proc.returncode != 0:
                if cmd[1] == "-c":
                    why = f"installed, but does not import: {_last_line(out)}"
                elif cmd[1:3] == ["-m", "venv"]:
                    why = f"{base_python} -m venv failed: {_last_line(out)}"
                else:
                    why = pip_failure(out, [p for p in packages if p in cmd], version)
                return False, f"Install failed: {why}", "\n".join(log)
        if dry_run:
            return True, f"dry run: pip would install {' '.join(packages)}", "\n".join(log)
        _commit(tmp, venv)
        return True, f"installed {' '.join(packages)} into {venv}", "\n".join(log)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)  # gone after a rename; the half-made venv otherwise


def _commit(tmp, venv):
    """Rename the finished venv `tmp` to `venv`, replacing an older one only after it is ready."""
    old = None
    if os.path.exists(venv):
        old = tempfile.mkdtemp(prefix=f".{os.path.basename(venv)}-old-", dir=os.path.dirname(venv))
        os.rmdir(old)
        os.rename(venv, old)
    os.rename(tmp, venv)
    _relocate(venv, tmp)
    if old:
        shutil.rmtree(old, ignore_errors=True)
