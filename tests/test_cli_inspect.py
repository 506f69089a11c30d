"""`python -m core inspect`, the subcommand registry, and `core` without bpy."""
import ast
import os
import json
import pathlib
import subprocess
import sys

import pytest

from core import cli
from core.mocap import load
from core.mocap.synthetic import write_walk_bvh
from mocap_fixtures import TINY_ASF, tiny_amc
from conftest import ROOT

CORE = ROOT / "core"


@pytest.fixture
def walk(tmp_path):
    return write_walk_bvh(tmp_path / "walk.bvh", frames=60, fps=30.0)


def _run(capsys, *argv):
    status = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_inspect_text(capsys, walk):
    status, out, err = _run(capsys, "inspect", walk)
    assert status == 0 and not err
    for text in ("60 at 30 fps", "2.000 s", "up axis    y", "units      cm", "LeftUpLeg", "Xrotation", "position"):
        assert text in out
    assert "height     1." in out


def test_inspect_json(capsys, walk):
    status, out, _ = _run(capsys, "inspect", walk, "--json")
    info = json.loads(out)
    clip = load(walk)
    assert status == 0
    assert info["frames"] == 60 and info["fps"] == 30 and info["duration_s"] == pytest.approx(2.0)
    assert info["joints"] == len(clip.skeleton.joints) == len(info["skeleton"])
    assert info["skeleton"][0] == {"name": "Hips", "parent": None, "end_sites": 0,
                                   "channels": ["position", "Zrotation", "Xrotation", "Yrotation"]}
    assert info["up_axis"] == "y" and info["units"] == "cm" and 1.5 < info["height_m"] < 2.0


def test_inspect_amc_with_asf_and_options(capsys, tmp_path):
    (tmp_path / "t.asf").write_text(TINY_ASF)
    (tmp_path / "t.amc").write_text(tiny_amc(5))
    status, out, _ = _run(capsys, "inspect", tmp_path / "t.amc", "--asf", tmp_path / "t.asf", "--json", "--fps", "60")
    info = json.loads(out)
    assert status == 0 and info["frames"] == 5 and info["fps"] == 60 and info["units"] == "cmu"
    status, out, _ = _run(capsys, "inspect", tmp_path / "t.amc", "--asf", tmp_path / "t.asf", "--json", "--units", "0.01")
    assert json.loads(out)["metres_per_unit"] == 0.01


def test_inspect_up_and_units_override(capsys, walk):
    status, out, _ = _run(capsys, "inspect", walk, "--json", "--up", "z", "--units", "mm")
    info = json.loads(out)
    assert status == 0 and info["up_axis"] == "z" and info["units"] == "mm"


@pytest.mark.parametrize("argv,words", [
    (["inspect", "{tmp}/missing.bvh"], ["missing.bvh", "no such file"]),
    (["inspect", "{tmp}/bad.bvh"], ["bad.bvh", "line 4", "OFFSET"]),
    (["inspect", "{tmp}/t.amc"], ["t.amc", ".asf"]),
    (["inspect", "{tmp}/t.txt"], ["t.txt", "unknown file type"]),
    (["inspect", "{walk}", "--units", "furlong"], ["--units", "furlong"]),
    (["inspect", "{walk}", "--fps", "-3"], ["--fps"]),
])
def test_inspect_errors(capsys, tmp_path, walk, argv, words):
    (tmp_path / "bad.bvh").write_text("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0\n")
    (tmp_path / "t.amc").write_text(tiny_amc())
    (tmp_path / "t.txt").write_text("hello")
    status, out, err = _run(capsys, *[a.format(tmp=tmp_path, walk=walk) for a in argv])
    assert status == 1 and not out
    assert err.startswith("error: ") and "Traceback" not in err
    for w in words:
        assert w in err


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["inspect"])
    assert info.value.code == 2
    with pytest.raises(SystemExit):
        cli.main(["no-such-command"])


def test_registry_finds_every_command_module():
    names = cli.command_modules()
    assert {"inspect", "demo"} <= set(names)
    for name, module in names.items():
        assert callable(module.add_parser) and callable(module.run), name
    parser = cli.build_parser()
    assert parser.parse_args(["inspect", "x.bvh"])._run is names["inspect"].run


def test_demo_clip_is_the_ballet_clip_in_examples(tmp_path):
    """`make demo` trains on examples/05_06.amc with 08.asf (never ../shared), and falls back
    to the generated walk where examples/ is absent (the installed extension)."""
    from core.commands.demo import demo_clip
    from core.mocap import load

    path, asf, what = demo_clip(str(tmp_path))
    assert path == str(ROOT / "examples" / "05_06.amc") and asf == str(ROOT / "examples" / "08.asf")
    assert "05_06" in what and not os.listdir(tmp_path), "nothing generated"
    clip = load(path, asf=asf)
    assert clip.frames > 800 and len(clip.skeleton.names) == 31
    assert "mocap.cs.cmu.edu" in (ROOT / "examples" / "README.md").read_text() and "NSF EIA-0196217" in (
        ROOT / "examples" / "README.md").read_text()
    path, asf, what = demo_clip(str(tmp_path), examples=str(tmp_path / "none"))
    assert asf is None and path.endswith("synthetic_walk.bvh") and "not found" in what


def test_batch_demo_runs_on_the_examples_and_ends_with_the_report(tmp_path):
    from types import SimpleNamespace

    sys.path.insert(0, str(ROOT))
    from rfc_blender.batch import demo_commands

    cmds = demo_commands(SimpleNamespace(out=str(tmp_path), synthetic=False, minutes=3.0, iterations=0, tiny=False,
                                         python=""))
    assert cmds[0] == ["import", str(ROOT / "examples" / "05_06.amc"), "--asf", str(ROOT / "examples" / "08.asf")]
    assert [c[0] for c in cmds] == ["import", "train", "bake", "preview", "save", "report"]
    from core.commands.demo import DEMO_SETTINGS

    train = cmds[1]
    # through the ballet leap in 3 min, and on to 7.5 while no evaluation has played the clip whole
    settings = json.loads(train[train.index("--settings") + 1])
    assert settings == {**DEMO_SETTINGS, "budget": {"minutes": 3.0, "max_minutes": 7.5}}
    walk = demo_commands(SimpleNamespace(out=str(tmp_path / "w"), synthetic=True, minutes=1.0, iterations=0,
                                         tiny=False, python=""))
    assert "--settings" not in walk[1]  # the generated walk trains with the defaults


def test_batch_train_settings_merge_over_tiny_and_bad_json_is_refused():
    from types import SimpleNamespace

    sys.path.insert(0, str(ROOT))
    from rfc_blender.batch import TINY, BatchError, _train_overrides

    def overrides(settings, tiny=False):
        return _train_overrides(SimpleNamespace(settings=settings, tiny=tiny))

    assert overrides("") is None and overrides("", tiny=True) == TINY
    assert overrides('{"env": {"residual_log_std": -1.0}}') == {"env": {"residual_log_std": -1.0}}
    merged = overrides('{"env": {"residual_log_std": -1.0}, "seed": 3}', tiny=True)
    assert merged["env"] == {**TINY["env"], "residual_log_std": -1.0} and merged["ppo"] == TINY["ppo"]
    assert merged["seed"] == 3
    with pytest.raises(BatchError, match="--settings: not valid JSON"):
        overrides('{"env": ')
    with pytest.raises(BatchError, match="expected a JSON object"):
        overrides("[1, 2]")


def test_demo_clip_without_shared_data(tmp_path):
    from core.commands.demo import demo_clip

    from core.mocap import load

    path, asf, what = demo_clip(str(tmp_path), synthetic=True)
    clip = load(path)
    assert asf is None and "synthetic" in what and clip.frames > 30 and 1.5 < clip.height_m() < 2.0


# ---- core without bpy -------------------------------------------------------------------

BLOCK_BPY = "import sys; sys.modules['bpy'] = None; "


def _python(code, *args, cwd=ROOT):
    return subprocess.run([sys.executable, "-c", BLOCK_BPY + code, *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_core_imports_without_bpy():
    res = _python("import core, core.mocap, core.cli, core.rotations, core.errors, core.mocap.synthetic; "
                  "core.cli.command_modules(); print('ok')")
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr


def test_cli_runs_without_bpy(walk, tmp_path):
    run = "import runpy; sys.argv = ['core'] + sys.argv[1:]; runpy.run_module('core', run_name='__main__')"
    res = _python(run, "inspect", walk, "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["frames"] == 60
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    res = _python(run, "inspect", bad)
    assert res.returncode == 1 and res.stdout == ""
    assert res.stderr.strip().splitlines() == [res.stderr.strip()]  # one line, no traceback
    assert str(bad) in res.stderr and "line 3" in res.stderr


def _imports(path):
    """(module names imported, relative?) of one source file."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, False
        elif isinstance(node, ast.ImportFrom):
            yield node.module or "", node.level > 0
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in (
                "import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant):
            yield str(node.args[0].value), str(node.args[0].value).startswith(".")


def test_no_core_module_imports_bpy_or_core_absolutely():
    """core never imports bpy, and imports itself only relatively (it is also a subpackage)."""
    files = sorted(CORE.rglob("*.py"))
    assert len(files) > 10
    for path in files:
        for name, relative in _imports(path):
            root = name.split(".")[0]
            assert root != "bpy" or relative, f"{path.relative_to(ROOT)} imports {name}"
            assert relative or root not in ("core", "rfc_blender"), f"{path.relative_to(ROOT)}: absolute import of {name}"
