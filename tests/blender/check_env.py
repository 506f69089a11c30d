"""Preferences: 'Check training environment' reports, 'Install training environment' refuses
without online access and installs from a local wheel folder into the extension's user folder.

usage: python check_env.py WHEEL_DIR
Also: the plan for Blender's own Python (pins, torch index, why) as the preferences draw it,
and a failing re-install (one line, the working environment kept).
"""
import os
import subprocess
import sys
from types import SimpleNamespace

import common
from common import StubLayout


def call(op, **kwargs):
    try:
        return sorted(op(**kwargs)), ""
    except RuntimeError as err:  # the operator's ERROR report
        return ["CANCELLED"], str(err)


def main(wheel_dir):
    import bpy

    common.use_source_tree()
    from rfc_blender import jobs, prefs

    out = {"online_access": bpy.app.online_access}
    prefs.FALLBACK.python_path = "/nonexistent/python3"
    out["bogus"] = prefs.check_environment()
    prefs.FALLBACK.python_path = ""
    out["auto"] = prefs.check_environment()
    out["blender_has_engine"] = jobs.check_interpreter(sys.executable)["ok"]  # bpy 5.1+ (Python 3.13): no torch
    assert bpy.ops.rfc.check_environment() == {"FINISHED"}
    out["refused"] = call(bpy.ops.rfc.install_environment)
    out["venv_after_refusal"] = os.path.exists(prefs.venv_dir())
    prefs.FALLBACK.wheel_dir = wheel_dir
    out["install"] = call(bpy.ops.rfc.install_environment, packages="rfc_tiny_pkg==0.1")
    out["install_state"] = prefs.INSTALL["state"]
    venv_py = jobs.venv_python(prefs.venv_dir())
    out["venv_in_user_dir"] = venv_py.startswith(prefs.user_dir())
    proc = subprocess.run([venv_py, "-c", "import rfc_tiny_pkg; print(rfc_tiny_pkg.VALUE)"], capture_output=True,
                          text=True)
    out["tiny_value"] = proc.stdout.strip()
    prefs.FALLBACK.python_path = venv_py
    out["venv_check"] = prefs.check_environment()
    out["python"] = list(sys.version_info[:2])
    out["plan"] = prefs.install_plan()
    out["plan_lines"] = prefs.plan_lines()
    calls = []
    prefs.RFCPreferences.draw(SimpleNamespace(layout=StubLayout(calls)), bpy.context)
    out["prefs_labels"] = [text for name, text in calls if name == "label"]
    prefs.FALLBACK.ray_address = "auto"
    out["plan_ray"] = prefs.install_plan()
    prefs.FALLBACK.ray_address = ""
    # A failing install (the pin's wheel is not in the folder): one line naming it, nothing left.
    out["failed"] = call(bpy.ops.rfc.install_environment, packages="rfc_tiny_pkg==0.2")
    out["failed_state"] = prefs.INSTALL["state"]
    out["user_dir_after_failure"] = sorted(os.listdir(os.path.dirname(prefs.venv_dir())))
    common.result(**out)


if __name__ == "__main__":
    common.run(main)
