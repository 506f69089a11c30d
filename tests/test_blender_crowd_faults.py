"""Issue 16: a synthesis worker killed mid-crowd (bpy, own process: tests/blender/check_crowd_kill.py).

Bake Crowd from the bundled synthesizer (no training), one worker process per character;
character 1's worker gets a real SIGKILL while it runs. The bake names that character in one
line and, by On Failure, bakes the others (the collection holds exactly them, their bones
follow their synthesis results) or adds nothing (the scene is as before)."""
from blender.runner import run_script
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
