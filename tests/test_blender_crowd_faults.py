"""Issue 16: a synthesis worker killed mid-crowd (bpy, own process: tests/blender/check_crowd_kill.py).

Bake Crowd from the bundled synthesizer (no training), one worker process per character;
character 1's worker gets a real SIGKILL while it runs. The bake names that character in one
line and, by On Failure, bakes the others (the collection holds exactly them, their bones
follow their synthesis results) or adds nothing (the scene is as before). The batch
`bake-crowd --on-failure bake-none` with a worker killed prints one error line, no traceback."""
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from blender.runner import BPY_PYTHON, ROOT, TRAIN_PYTHON, run_script
from faults import record

COUNT, SECONDS = 3, 1.0


def test_a_synthesis_worker_killed_mid_crowd_fails_only_its_character(tmp_path):
    out = run_script("check_crowd_kill.py", tmp_path, COUNT, SECONDS, user_dir=tmp_path, timeout=400)
    for case in ("none", "others"):
        kill, line = out[case]["kill"], out[case]["line"]
        assert kill["was_running"] and not kill["result_written"], f"killed mid-synthesis: {kill}"
        assert kill["returncode"] == -9 and not kill["victim_result_exists"], kill
        seed = out[case]["failed"][0][1]
        assert out[case]["failed"] == [[1, seed]], out[case]["failed"]
        assert f"character 1 (seed {seed})" in line and "killed by signal 9" in line, line
        assert "\n" not in line and "Traceback" not in line, line

    none = out["none"]
    assert none["discarded"] and "nothing was baked" in none["line"], none["line"]
    assert none["same_scene"], "bake-none with a failure: the scene is exactly as before (rig import undone)"
    assert none["summary"]["collection"] is None and none["summary"]["failed"] == [1]
    record("synthesis worker killed mid-crowd (bake none)", survived=1, lost="the crowd (by choice)")

    others = out["others"]
    assert f"baked the other {COUNT - 1} of {COUNT}" in others["line"], others["line"]
    rig = others["rig"]
    assert others["characters"] == [f"{rig}_crowd_000", f"{rig}_crowd_002"], others["characters"]
    assert others["char_seeds"] == [3000, 3002] and others["action_seeds"] == [3000, 3002]
    assert others["new_actions"] == COUNT - 1 and others["victim_objects"] == [], "no half-made character"
    assert others["new_objects_all_in_collection"] and others["members_are_baked"]
    assert others["new_collections"] == [others["collection"]]
    assert max(others["pos_err_mm"]) < 1.0, "each baked character follows its own synthesis result"
    record("synthesis worker killed mid-crowd (bake others)", survived=1, lost="the killed character")


def synth_workers(marker):
    """{pid: argv} of the running synth_many processes whose command line holds `marker`."""
    found = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                argv = f.read().decode(errors="replace").split("\0")
        except OSError:
            continue
        if "rfc_blender.synth_many" in argv and any(marker in a for a in argv):
            found[int(pid)] = argv
    return found


def kill_worker_of(seed, marker, killed, timeout=120.0):
    """SIGKILL the worker synthesizing `seed` after it has run 0.5 s (found among the processes)."""
    t0, seen = time.time(), None
    while time.time() - t0 < timeout and not killed:
        for pid, argv in synth_workers(marker).items():
            if str(seed) in argv[argv.index("--seeds") + 1:argv.index("--outs")]:
                seen = seen or time.time()
                if time.time() - seen > 0.5:
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
        time.sleep(0.05)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds the worker in /proc")
def test_batch_bake_crowd_with_a_killed_worker_prints_one_error_line(tmp_path):
    """batch bake-crowd --on-failure bake-none: the worker process of seed 5001 (found among the
    running processes) is killed; the batch exits 1 with one `error` line naming it, no traceback."""
    killed = []
    killer = threading.Thread(target=kill_worker_of, args=(5001, str(tmp_path), killed), daemon=True)
    killer.start()
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path), PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([BPY_PYTHON, str(ROOT / "rfc_blender" / "batch.py"), "bake-crowd", "--bundled",
                           "--count", "3", "--seconds", "1", "--seed", "5", "--workers", "3", "--python", TRAIN_PYTHON,
                           "--on-failure", "bake-none", "+", "save", str(tmp_path / "crowd.blend")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    killer.join(5)
    text = proc.stdout + proc.stderr
    assert killed, f"no worker of seed 5001 was found to kill\n{text[-3000:]}"
    errors = [line for line in proc.stderr.splitlines() if line.startswith("[rfc] error in `bake-crowd`")]
    assert proc.returncode == 1 and len(errors) == 1, text[-3000:]
    assert "character 1 (seed 5001)" in errors[0] and "killed by signal 9" in errors[0], errors[0]
    assert "nothing was baked" in errors[0] and "Traceback" not in text, text[-3000:]
    assert not (tmp_path / "crowd.blend").exists(), "the commands after the failed crowd do not run"
    print(errors[0])
    record("synthesis worker killed mid-crowd (bake none)", survived=1, lost="the crowd (by choice)")
