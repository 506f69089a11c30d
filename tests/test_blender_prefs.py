"""Preferences (bpy, own process): the environment check says what is missing and how to fix
it; the installer honours Blender's Online Access and installs from a local wheel folder."""
import zipfile

from blender.runner import run_script


def tiny_wheel(folder):
    """A minimal pure-Python wheel `rfc_tiny_pkg 0.1` (what pip needs: code, METADATA, WHEEL, RECORD)."""
    folder.mkdir()
    info = "rfc_tiny_pkg-0.1.dist-info"
    files = {"rfc_tiny_pkg/__init__.py": "VALUE = 42\n",
             f"{info}/METADATA": "Metadata-Version: 2.1\nName: rfc_tiny_pkg\nVersion: 0.1\n",
             f"{info}/WHEEL": "Wheel-Version: 1.0\nGenerator: test\nRoot-Is-Purelib: true\nTag: py3-none-any\n"}
    files[f"{info}/RECORD"] = "".join(f"{name},,\n" for name in files) + f"{info}/RECORD,,\n"
    with zipfile.ZipFile(folder / "rfc_tiny_pkg-0.1-py3-none-any.whl", "w") as zf:
        for name, text in files.items():
            zf.writestr(name, text)
    return folder


def test_check_and_install_environment(tmp_path):
    wheels = tiny_wheel(tmp_path / "wheels")
    out = run_script("check_env.py", wheels, user_dir=tmp_path, timeout=300)
    assert not out["bogus"]["ok"] and "not an executable" in out["bogus"]["message"]
    assert any("Install training environment" in line for line in out["bogus"]["lines"]), "says how to fix it"
    if out["blender_has_engine"]:
        assert out["auto"]["ok"] and out["auto"]["how"] == "Blender's own Python"
    else:  # found elsewhere (the installed environment, the project's .venv), or the report says how to fix it
        assert out["auto"]["how"] != "Blender's own Python"
        assert out["auto"]["ok"] or any("Install training environment" in line for line in out["auto"]["lines"])
    assert out["online_access"] is False  # the bpy module runs with online access off
    assert out["refused"][0] == ["CANCELLED"] and "Online access is disabled" in out["refused"][1]
    assert not out["venv_after_refusal"]
    assert out["install"][0] == ["FINISHED"], out["install"]
    assert out["install_state"] == "done" and out["venv_in_user_dir"] and out["tiny_value"] == "42"
    check = out["venv_check"]
    assert not check["ok"] and check["missing"] == ["numpy", "mujoco", "torch"]
    assert "lacks numpy, mujoco, torch" in check["message"] and "mujoco==3.3.7" in check["message"]
    # the plan for Blender's own Python: numpy 2 on 3.13 (5.1+), the CPU torch on Linux; the preferences say why
    plan, numpy = out["plan"], "1.26.4" if out["python"] == [3, 11] else "2.3.5"
    assert plan["pins"] == {"mujoco": "3.3.7", "torch": "2.13.0", "numpy": numpy}
    assert plan["torch_index"] == "https://download.pytorch.org/whl/cpu"
    assert out["plan_lines"] == plan["reasons"] and "CPU index" in plan["reasons"][-1]
    assert out["plan_ray"]["pins"]["ray"] == "2.61.0"
    assert set(plan["reasons"]) <= set(out["prefs_labels"]), "the preferences show what was chosen and why"
    assert "Tested with Blender 4.2, 4.5, 5.0, 5.3" in out["prefs_labels"]
    assert out["failed"][0] == ["CANCELLED"] and out["failed_state"] == "failed"
    assert out["failed"][1].strip() == ("Error: Install failed: rfc_tiny_pkg==0.2: no wheel of it for Python %d.%d on "
                                        "this platform" % tuple(out["python"]))
    assert out["user_dir_after_failure"] == ["jobs", "venv"], "the failed re-install left the working environment alone"
