"""The add-on's quality readout and Bake at any time (bpy, own process): the panels draw the
latest evaluation and the best so far from evals.jsonl; Bake Physics plays best.pt while the
worker still trains."""
from blender.runner import run_script


def test_quality_readout_and_bake_while_running(tmp_path):
    out = run_script("check_quality.py", tmp_path, user_dir=tmp_path, timeout=240)
    assert out["hand_state"] == "running"
    labels = out["hand_labels"]
    assert "Latest eval at 2:30 (iteration 50): success" in labels, labels
    assert "MPJPE 92 mm world, 45 mm root-relative" in labels
    assert "Residual force 10% of body weight (70 N)" in labels
    assert "Best so far at 2:00 (iteration 40): success, 85 mm world, 40 mm root-relative" in labels
    assert out["hand_best_iteration"] == 40, "the last evaluation flagged best, not the first"
    assert "Bake Physics (best: 85 mm)" in out["hand_operators"], "Bake is offered while the job runs"
    assert "eval: success, 92 mm" in out["hand_summary"]
    # a real worker: Bake from best.pt before the job ends
    assert out["can_bake_running"] and out["stale_before"]
    assert out["bake"] == ["FINISHED"] and out["baked"]
    assert out["state_after_bake"] == "running" and not out["policy_pt_after_bake"], "baked while it trains"
    assert out["metrics_policy"] == "best" and out["metrics_iteration"] in out["best_iterations"]
    assert any(t.startswith("Latest eval at ") for t in out["real_labels"]), out["real_labels"]
    assert out["final_state"] == "cancelled"
