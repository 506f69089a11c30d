"""The synthesizer the add-on ships (models/cmu_locomotion) and how it is kept: a model folder
whose jobs name their clips and each other relative to themselves, so it moves as a whole;
`core snapshot` of a job still training; resume from a moved snapshot."""
import json
import shutil

import numpy as np
import torch

from conftest import ROOT
from kinematic_fixtures import TINY_NETS, clip_paths, core

MODEL = ROOT / "models" / "cmu_locomotion"


def test_the_bundled_synthesizer_is_self_contained_and_plays():
    from core.synthesis.synthesize import load_synthesizer, synthesize

    kin = json.loads((MODEL / "kinematic" / "config.json").read_text())
    assert kin["data"]["clips"] and all(c.startswith("../clips/") for c in kin["data"]["clips"])
    assert len(kin["data"]["clips"]) == len(list((MODEL / "clips").glob("*.bvh"))) == 41
    assert json.loads((MODEL / "control" / "config.json").read_text())["kinematic"] == "../kinematic"
    assert not any("bandai" in c.lower() for c in kin["data"]["clips"]), "never ship a model of Bandai data"
    synth = load_synthesizer(MODEL / "control")
    assert len(synth.problem.test) == 6 and len(synth.problem.train) == 35, "the clip-disjoint split of Table 1"
    run = synthesize(synth, 1.0, seed=3)
    assert run["qpos"].shape[0] == 31 and np.isfinite(run["qpos"]).all()


def test_snapshot_of_a_training_job_moves_resumes_and_plays(tmp_path):
    live = tmp_path / "live"
    (live / "clips").mkdir(parents=True)
    for c in clip_paths():
        shutil.copy(c, live / "clips")
    cfg = tmp_path / "kinematic.json"
    cfg.write_text(json.dumps({"cvae": TINY_NETS["cvae"], "steps_per_iteration": 4,
                               "data": {"stride": 3, "clips": [f"../clips/{p.name}" for p in (live / "clips").iterdir()]}}))
    proc = core("train-kinematic", "--config", cfg, "--iterations", 2, "--job-dir", live / "kinematic", "--quiet")
    assert proc.returncode == 0, proc.stderr
    dual_cfg = tmp_path / "control.json"
    dual_cfg.write_text(json.dumps({"kinematic": "../kinematic", "env": {"num_envs": 4, "num_threads": 1},
                                    "sampler": {"backend": "local", "workers": 1}}))
    proc = core("train-dual", dual_cfg, "--job-dir", live / "control", "--iterations", 2, "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((live / "control" / "config.json").read_text())["kinematic"] == "../kinematic"
    # a job still running has no policy.pt of its last checkpoint yet: the snapshot writes it
    final = torch.load(live / "control" / "policy.pt", weights_only=True)
    (live / "control" / "policy.pt").unlink()
    (live / "control" / "policy.json").unlink()
    moved = tmp_path / "elsewhere" / "model"
    for stage in ("kinematic", "control"):
        proc = core("snapshot", live / stage, moved / stage)
        assert proc.returncode == 0, proc.stderr
    shutil.copytree(live / "clips", moved / "clips")
    shutil.rmtree(live)
    snap = torch.load(moved / "control" / "policy.pt", weights_only=True)
    for key, value in final["policy"].items():
        assert torch.equal(snap["policy"][key], value), key
    assert json.loads((moved / "control" / "status.json").read_text())["state"] != "running"
    assert sorted(p.name for p in (moved / "control").iterdir()) == [
        "checkpoint.json", "checkpoint.pt", "config.json", "policy.json", "policy.pt", "progress.jsonl", "status.json"]
    proc = core("train-dual", "--resume", "--job-dir", moved / "control", "--iterations", 3, "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((moved / "control" / "policy.json").read_text())["iteration"] == 3
    proc = core("synthesize", moved / "control", "--seconds", 1, "--seed", 1, "--out", tmp_path / "r.npz", "--json")
    assert proc.returncode == 0, proc.stderr
    fig = json.loads(proc.stdout.strip().splitlines()[-1])
    assert fig["frames"] == 31 and {"stance_left_pct", "stance_right_pct"} <= set(fig)
