"""The training environment the add-on installs (rfc_blender/env_install.py, no bpy): the pins
chosen for Python 3.11 and 3.13 have wheels for it; a real venv from a Python 3.13 base through
the add-on's own install code, from a local wheel folder (no network); a failing install says
which package and why in one line and leaves nothing half-made."""
import subprocess
import sys

import pytest

from blender.runner import ROOT
from wheel_cache import python313, wheels

if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from rfc_blender import env_install, jobs  # noqa: E402

SMALL = {(3, 11): ["numpy==1.26.4", "mujoco==3.3.7"], (3, 13): ["numpy==2.3.5", "mujoco==3.3.7"]}
"""The pins with small wheels, per Python (torch is checked by its pin and index only)."""


def resolve_offline(folder, version, requirements):
    """pip's resolution of `requirements` for Python `version` from `folder` alone (returncode, output)."""
    cmd = [sys.executable, "-m", "pip", "install", "--dry-run", "--ignore-installed", "--no-index", "--find-links",
           str(folder), "--only-binary=:all:", "--python-version", f"{version[0]}.{version[1]}", "--target",
           str(folder / ".dry-target"), *requirements]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    return proc.returncode, proc.stdout + proc.stderr


@pytest.mark.parametrize("version", [(3, 11), (3, 13)])
def test_chosen_pins_have_wheels_for_the_python(version):
    plan = env_install.plan(version, "Linux", "x86_64")
    small = [f"{m}=={v}" for m, v in plan["pins"].items() if m != "torch"]
    assert sorted(small) == sorted(SMALL[version])
    assert plan["pins"]["torch"] == "2.13.0" and plan["torch_index"] == "https://download.pytorch.org/whl/cpu"
    folder = wheels(version, small)
    code, out = resolve_offline(folder, version, small)
    assert code == 0, out
    assert any("CPU index" in r for r in plan["reasons"])
    if version == (3, 13):  # why numpy 2: the 3.11 pin has no wheel for 3.13
        assert "numpy 1.26.4 has no wheel for Python 3.13" in plan["reasons"][1]
        code, out = resolve_offline(folder, version, ["numpy==1.26.4"])
        assert code != 0 and "No matching distribution found for numpy==1.26.4" in out
    else:  # 3.11 is the project's own venv: the same pins as requirements.txt
        pinned = [s.strip() for s in (ROOT / "requirements.txt").read_text().splitlines() if "==" in s]
        assert {f"{m}=={v}" for m, v in plan["pins"].items()} <= set(pinned)
        assert plan["pins"] == jobs.PINS


def test_torch_index_and_untested_pythons():
    assert env_install.plan((3, 13), "Windows")["torch_index"] is None
    assert env_install.plan((3, 11), "Darwin", "arm64")["torch_index"] is None
    assert env_install.plan((3, 11), "Linux", "aarch64", ray=True)["pins"]["ray"] == "2.61.0"
    with pytest.raises(ValueError, match=r"^Python 3.14 has no tested pins"):
        env_install.plan((3, 14), "Linux")
    steps = env_install.commands("/v", "/py", ["mujoco==3.3.7", "torch==2.13.0", "numpy==2.3.5"],
                                 index=env_install.CPU_INDEX)
    assert steps[0] == ["/py", "-m", "venv", "/v"]
    assert steps[1][-3:] == ["--index-url", env_install.CPU_INDEX, "torch==2.13.0"], "only torch from PyTorch's index"
    assert steps[2][-2:] == ["mujoco==3.3.7", "numpy==2.3.5"] and "--index-url" not in steps[2]
    assert all("--only-binary=:all:" in s for s in steps[1:]), "never compile from source"


def test_install_from_python313_base_from_local_wheels(tmp_path):
    py313 = python313()
    folder = wheels((3, 13), SMALL[(3, 13)])
    venv = tmp_path / "env" / "venv"
    ok, message, log = env_install.install(str(venv), SMALL[(3, 13)], base_python=py313, wheel_dir=str(folder))
    assert ok, message + "\n" + log[-3000:]
    python = env_install.venv_python(str(venv))
    code = "import sys, numpy, mujoco; print(sys.version_info[:2], numpy.__version__, mujoco.__version__)"
    out = subprocess.run([python, "-c", code], capture_output=True, text=True, check=True).stdout.split(")")
    assert out[0] == "(3, 13" and out[1].split() == ["2.3.5", "3.3.7"]
    assert sorted(p.name for p in venv.parent.iterdir()) == ["venv"], "the temporary build folder is gone"
    pip = (venv / "bin" / "pip").read_text().splitlines()[0]
    assert pip.startswith(f"#!{venv}/bin/python"), "renamed into place with its scripts pointing there"
    assert "--no-index" in log and "--only-binary=:all:" in log

    # A failing re-install: one line naming the package and why; the working environment stays.
    ok, message, log = env_install.install(str(venv), ["numpy==1.26.4", "mujoco==3.3.7"], base_python=py313,
                                           wheel_dir=str(folder))
    assert not ok and "\n" not in message
    assert message == "Install failed: numpy==1.26.4: no wheel of it for Python 3.13 on this platform"
    assert sorted(p.name for p in venv.parent.iterdir()) == ["venv"], "no half-made environment left"
    assert subprocess.run([python, "-c", "import numpy, mujoco"]).returncode == 0


def test_failed_first_install_leaves_nothing(tmp_path):
    venv = tmp_path / "venv"
    ok, message, _ = env_install.install(str(venv), ["rfc-no-such-package==1.0"], base_python=sys.executable,
                                         wheel_dir=str(tmp_path))
    py = "%d.%d" % sys.version_info[:2]
    assert not ok and f"rfc-no-such-package==1.0: no wheel of it for Python {py}" in message
    assert list(tmp_path.iterdir()) == []
    ok, message, _ = env_install.install(str(venv), ["numpy==2.3.5"], base_python=str(tmp_path / "no-python"))
    assert not ok and "\n" not in message
    assert message.startswith(f"Install failed: {tmp_path / 'no-python'} could not run")
    assert list(tmp_path.iterdir()) == []
