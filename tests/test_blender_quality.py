"""The add-on's quality readout and Bake at any time (bpy, own process): the panels draw the
latest evaluation and the best so far from evals.jsonl; Bake Physics plays best.pt while the
worker still trains."""
from blender.runner import run_script


def test_quality_readout_and_bake_while_running(tmp_path):
    out = run_script("check_quality.py", tmp_path, user_dir=tmp_path, timeout=240)
    assert out["hand_state"] == "running"
    assert out["preview_size"] == [256, 160] and out["preview_err"] < 1e-6, "the panel's curve: its 1x pixels"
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


# ---- without Blender: the words of the readout, and which policy a result is stale against

import os  # noqa: E402
import sys  # noqa: E402

from blender.runner import ROOT  # noqa: E402

if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from rfc_blender import jobs, quality  # noqa: E402

METRICS = {"success": False, "fall_frame": 22, "frames": 23, "mpjpe_mm": 277.4, "mpjpe_root_mm": 92.0,
           "residual_force_mean_n": 300.0, "residual_force_peak_n": 466.0, "residual_force_body_weight_ratio": 0.43,
           "foot_skating_m_s": 0.27, "ref_foot_skating_m_s": 0.05, "ground_penetration_mm": 23.0,
           "policy": "best", "policy_iteration": 40}


def test_readout_words():
    assert quality.readout([]) == [("Quality: waiting for the first evaluation", "TIME")]
    only = dict(METRICS, wall_s=61.0, iteration=3, best=True)
    lines = [t for t, _ in quality.readout([only])]
    assert lines == ["Latest eval at 1:01 (iteration 3): fell at frame 22", "MPJPE 277 mm world, 92 mm root-relative",
                     "Residual force 43% of body weight (300 N)", "This is the best so far: Bake plays it"]
    off = dict(METRICS, fall_frame=None, off_track_frame=12)
    assert quality.outcome(off) == "off the motion from frame 12" and quality.outcome({"success": True}) == "success"
    assert quality.best_of([dict(only), dict(only, best=False)]) is not None
    assert quality.best_of([dict(only, best=False)]) == {}, "no flagged evaluation: no best"


def test_report_of_metrics():
    lines = quality.report(METRICS)
    assert lines[0].endswith("fell at frame 22 (the best policy, iteration 40)")
    assert "277 mm world, 92 mm root-relative" in lines[1] and "43% of body weight (300 N), peak 466 N" in lines[2]
    assert "0.27 m/s (the reference's own: 0.05 m/s)" in lines[3] and "23 mm" in lines[4]
    assert len(quality.report({"success": True, "mpjpe_mm": 50.0})) == 3, "missing figures are left out"
    slip = quality.report(dict(METRICS, foot_slip_m_s=0.04, ref_foot_slip_m_s=0.42))
    assert "foot slip:       0.04 m/s where a foot touches the floor (the reference's own: 0.42 m/s)" == slip[4]
    assert "23 mm" in slip[5]


def _touch(path, t):
    with open(path, "a"):
        pass
    os.utime(path, (t, t))


def test_result_is_stale_against_the_policy_evaluate_plays(tmp_path):
    job = str(tmp_path)
    _touch(tmp_path / "checkpoint.pt", 100)
    assert not jobs.JobInfo(job).can_bake, "a checkpoint alone is not a policy evaluate plays"
    assert jobs.result_is_stale(job), "no result.npz"
    _touch(tmp_path / "best.pt", 100)
    _touch(tmp_path / "result.npz", 200)
    assert jobs.JobInfo(job).can_bake and not jobs.result_is_stale(job)
    _touch(tmp_path / "best.pt", 300)
    assert jobs.result_is_stale(job), "a new best policy while the job runs"
    _touch(tmp_path / "result.npz", 400)
    _touch(tmp_path / "policy.pt", 500)
    assert not jobs.result_is_stale(job), "the final policy.pt does not replace the best one"
    os.remove(tmp_path / "best.pt")
    assert jobs.result_is_stale(job) and jobs.policy_file(job).endswith("policy.pt"), "a job without evaluations"
