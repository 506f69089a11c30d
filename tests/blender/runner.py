"""Run bpy test scripts in their own process (bpy loads once per process and keeps state).

Each `tests/test_blender_*.py` test calls `run_script("check_x.py", args...)`: the script
runs with this interpreter (the venv's, which has the bpy module) or, when the environment
variable RFC_BPY_PYTHON names another Python (e.g. a venv with `bpy==4.2.*`, see
`make test-compat`), with that one; RFC_TRAIN_PYTHON names the training interpreter the
scripts give the add-on (default: the one running them); a scratch Blender user
folder (BLENDER_USER_RESOURCES) so the real preferences are never touched, and no shell.
It must print one `RFC_RESULT {json}` line and exit 0; the parsed JSON is returned.
"""
import importlib.util
import json
import os
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RESULT_TAG = "RFC_RESULT "
BPY_PYTHON = os.environ.get("RFC_BPY_PYTHON") or sys.executable
"""The interpreter that runs the bpy scripts: RFC_BPY_PYTHON if set, else this one."""
TRAIN_PYTHON = os.environ.get("RFC_TRAIN_PYTHON") or BPY_PYTHON
"""The training interpreter the tests hand to the add-on (RFC_TRAIN_PYTHON, else the bpy one;
common.TRAIN_PYTHON inside the scripts)."""


def run_script(script, *args, user_dir, timeout=120):
    """Run tests/blender/<script> with `args`; returns its RFC_RESULT dict, fails with its output."""
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user_dir), PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([BPY_PYTHON, str(HERE / script), *map(str, args)], cwd=str(user_dir),
                          env=env, capture_output=True, text=True, timeout=timeout)
    tail = f"\n--- stdout\n{proc.stdout[-4000:]}\n--- stderr\n{proc.stderr[-4000:]}"
    assert proc.returncode == 0, f"{script} exited with {proc.returncode}{tail}"
    lines = [line for line in proc.stdout.splitlines() if line.startswith(RESULT_TAG)]
    assert lines, f"{script} printed no {RESULT_TAG.strip()} line{tail}"
    return json.loads(lines[-1][len(RESULT_TAG):])


def blender_scripts_dir():
    """The `scripts` folder of the bpy module (Blender's bundled Python scripts), without importing bpy."""
    if BPY_PYTHON != sys.executable:  # the bpy module of the other interpreter
        code = "import importlib.util as u; s = u.find_spec('bpy'); print(s.origin if s else '')"
        origin = subprocess.run([BPY_PYTHON, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    else:
        spec = importlib.util.find_spec("bpy")
        origin = spec.origin if spec is not None else ""
    assert origin, f"the bpy module is not installed for {BPY_PYTHON}"
    found = sorted(pathlib.Path(origin).parent.glob("*/scripts/addons_core/bl_pkg"))
    assert found, "no addons_core/bl_pkg inside the bpy module"
    return found[-1].parents[1]


def extension_cli(*args, timeout=120):
    """Run Blender's own extension CLI (`blender --command extension ...`) from the bpy wheel.

    Uses the same valid-tags list as Blender; returns the CompletedProcess.
    """
    scripts = blender_scripts_dir()
    cli = scripts / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    tags = scripts / "modules" / "_bpy_internal" / "extensions" / "tags.py"
    cmd = [BPY_PYTHON, str(cli), args[0], "--valid-tags", str(tags), *map(str, args[1:])]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=str(ROOT))
