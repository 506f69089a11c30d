"""The synthesizer the add-on ships (models/cmu_locomotion) and how it is kept: a model folder
whose jobs name their clips and each other relative to themselves, so it moves as a whole;
`core snapshot` of a job still training; resume from a moved snapshot."""
import json
import shutil
import subprocess

import numpy as np
import pytest
import torch

from conftest import MOCAP, ROOT
from core.mocap.clipset import load_clipset
from kinematic_fixtures import TINY_DUAL_PPO, TINY_NETS, clip_paths, core

MODEL = ROOT / "models" / "cmu_locomotion"
SHARED_CLIPS = MOCAP / "cmu_locomotion"
"""The BVH takes the shipped model was trained on (../shared; absent on a user's machine)."""


def model_copy(dest, clips=None):
    """The shipped model's jobs copied to dest (no checkpoint) with its packed clips, or with
    `clips` (a folder of mocap files) as dest/clips/ in their place: the folder layout of a
    live training job, which reads the files its config names."""
    for stage in ("kinematic", "control"):
        shutil.copytree(MODEL / stage, dest / stage, ignore=shutil.ignore_patterns("checkpoint.*"))
    if clips is None:
        shutil.copy(MODEL / "clips.npz", dest / "clips.npz")
    else:
        (dest / "clips").symlink_to(clips, target_is_directory=True)
    return dest


def needs_shared_clips():
    if not SHARED_CLIPS.is_dir():
        pytest.skip(f"{SHARED_CLIPS} is not present on this machine")


def test_the_bundled_synthesizer_is_self_contained_and_plays():
    from core.synthesis.synthesize import load_synthesizer, synthesize

    kin = json.loads((MODEL / "kinematic" / "config.json").read_text())
    assert kin["data"]["clips"] and all(c.startswith("../clips/") for c in kin["data"]["clips"])
    assert not (MODEL / "clips").exists() and not list(MODEL.rglob("*.bvh")), "no mocap files in the repository"
    packed = load_clipset(MODEL / "clips.npz")
    assert sorted(packed.names) == sorted(c.split("/")[-1] for c in kin["data"]["clips"]) and len(packed.names) == 41
    assert json.loads((MODEL / "control" / "config.json").read_text())["kinematic"] == "../kinematic"
    assert not any("bandai" in c.lower() for c in kin["data"]["clips"]), "never ship a model of Bandai data"
    assert kin["data"]["loop_short_clips"], "the shipped CVAE learned runs from the looped short clips"
    synth = load_synthesizer(MODEL / "control")
    assert len(synth.problem.test) == 6 and len(synth.problem.train) == 35, "the clip-disjoint split of Table 1"
    run = synthesize(synth, 1.0, seed=3)
    assert run["qpos"].shape[0] == 31 and np.isfinite(run["qpos"]).all()


def test_the_bundled_synthesizer_walks_two_minutes_without_a_fall_facing_every_way():
    """Its falls came from an observation whose sign followed the way the character faced
    (EnvConfig.canonical_tilt): it fell only facing away from the data's way. Now it walks
    120 s on seed 1, sampled actions, at least a fifth of it facing more than 90 degrees away
    (about 10 s on one core; seed 1 starts from a run, which the run guard slows to a walk;
    session 23's shipped policy walks straight, so whichever way a seed starts it keeps: it
    faces away 93 % of the time on seed 1, 2 % on seed 0, none on seed 3)."""
    from core.kinematic.poses import ROOT_QUAT, heading
    from core.synthesis.synthesize import load_synthesizer, synthesize

    synth = load_synthesizer(MODEL / "control")
    assert synth.job.env.canonical_tilt
    run = synthesize(synth, 120.0, seed=1)
    yaw = np.array([heading(q / np.linalg.norm(q)) for q in run["qpos"][:, ROOT_QUAT]])
    assert run["falls"] == 0, f"fell at frames {run['restart_frames'].tolist()}"
    assert (np.abs(np.angle(np.exp(1j * yaw))) > np.pi / 2).mean() > 0.2


def test_packed_clips_synthesize_as_the_mocap_files(tmp_path):
    """The shipped clips.npz stands for the BVH takes: the same clips, humanoid and split,
    and a sampled 2 s synthesis from it lands its bodies where the BVH-built one does."""
    from core.synthesis.synthesize import load_synthesizer, synthesize

    needs_shared_clips()
    packed = load_synthesizer(MODEL / "control")
    files = load_synthesizer(model_copy(tmp_path / "live", SHARED_CLIPS) / "control")
    assert packed.problem.clips.names == files.problem.clips.names
    assert (packed.problem.train, packed.problem.test) == (files.problem.train, files.problem.test)
    assert packed.problem.humanoid.to_xml() == files.problem.humanoid.to_xml()
    assert packed.problem.lift_m == files.problem.lift_m
    a, b = synthesize(packed, 2.0, seed=5), synthesize(files, 2.0, seed=5)
    gap = np.linalg.norm(a["body_pos"] - b["body_pos"], axis=-1).max()
    print(f"packed vs BVH synthesis: bodies within {gap * 1000:.3g} mm over {a['body_pos'].shape[0]} frames")
    assert gap < 1e-3 and a["falls"] == b["falls"]


def test_pack_clips_reproduces_the_shipped_file(tmp_path):
    needs_shared_clips()
    out = tmp_path / "clips.npz"
    proc = core("pack-clips", MODEL, "--source", SHARED_CLIPS, "--out", out)
    assert proc.returncode == 0, proc.stderr
    new, shipped = load_clipset(out), load_clipset(MODEL / "clips.npz")
    assert new.names == shipped.names and (new.fps, new.repair, new.align) == (shipped.fps, shipped.repair, shipped.align)
    # to the last bits: BLAS may sum in another order from run to run (1e-16 apart)
    assert max(np.abs(x - y).max() for x, y in zip(new.qpos, shipped.qpos)) < 1e-12
    assert np.allclose(new.clip.motion.angles, shipped.clip.motion.angles, rtol=0, atol=1e-12)


def test_gait_and_table1_of_the_shipped_model_read_its_packed_clips(tmp_path):
    """Without any mocap file: `gait --model` and forecast-eval's held-out clips (Table 1)."""
    model = model_copy(tmp_path / "model")
    proc = core("gait", "--model", model, "--json")
    assert proc.returncode == 0, proc.stderr
    pooled = json.loads(proc.stdout)["pooled"]
    assert pooled["clips"] == 41 and 0.2 < pooled["foot_slip_m_s"] < pooled["foot_skating_m_s"]
    proc = core("forecast-eval", model / "kinematic", "--samples", 2, "--stride", 30, "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)["info"]
    assert info["eval_clip_names"] == ["35_04.bvh", "35_13.bvh", "35_31.bvh", "36_01.bvh", "38_02.bvh", "39_12.bvh"]


def test_held_out_packed_clips_are_the_held_out_mocap_files():
    from core.kinematic.model_data import model_clips
    from core.kinematic.models import load_forecaster

    needs_shared_clips()
    fc = load_forecaster(MODEL / "kinematic")
    packed = model_clips(fc, held_out=True)
    d = fc.meta["job"]["data"]
    d["clips"] = [str(SHARED_CLIPS / c.split("/")[-1]) for c in d["clips"]]
    fc.job_dir = SHARED_CLIPS / "kinematic"  # no clips.npz beside it: the files
    files = model_clips(fc, held_out=True)
    assert packed.names == files.names
    assert max(np.abs(x - y).max() for x, y in zip(packed.qpos, files.qpos)) < 1e-12
    assert packed.humanoid.to_xml() == files.humanoid.to_xml()


@pytest.mark.parametrize("damage, problem", [
    ("truncate", "not a readable .npz clip set"),
    ("nan", "non-finite qpos values"),
    ("other_clips", "its clips are not the model's"),
    ("other_settings", "were packed with"),
])
def test_a_damaged_clips_npz_is_one_clear_error(tmp_path, damage, problem):
    model = model_copy(tmp_path / "model")
    path = model / "clips.npz"
    if damage == "truncate":
        path.write_bytes(path.read_bytes()[:path.stat().st_size // 2])
    else:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        if damage == "nan":
            arrays["qpos"][100, 3] = np.nan
        elif damage == "other_clips":
            arrays["names"] = np.array([f"x{n}" for n in arrays["names"]])
        else:
            arrays["repair"] = ~arrays["repair"]
        np.savez(path, **arrays)
    proc = core("synthesize", model / "control", "--seconds", 0.5, "--out", tmp_path / "r.npz")
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()], "one line, no traceback"
    assert str(path) in proc.stderr and problem in proc.stderr, proc.stderr


def test_train_sh_restores_live_clips_from_the_shared_mocap(tmp_path):
    """A new machine: the live folders get their clips from ../shared (MOCAP), never from the
    repository; with none there, one clear error and no live clips folder."""
    script = MODEL / "train.sh"
    env = {"PATH": "/usr/bin:/bin", "LIVE": str(tmp_path / "live"), "MOCAP": str(tmp_path / "none")}
    proc = subprocess.run(["bash", script, "restore"], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1 and "no BVH clips to restore" in proc.stderr and str(tmp_path / "none") in proc.stderr
    assert not (tmp_path / "live" / "clips").exists()
    (tmp_path / "mocap").mkdir()
    for n in ("35_01.bvh", "35_02.bvh"):
        (tmp_path / "mocap" / n).write_text("HIERARCHY\n")
    env["MOCAP"] = str(tmp_path / "mocap")
    proc = subprocess.run(["bash", script, "restore"], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "live" / "clips").iterdir()) == ["35_01.bvh", "35_02.bvh"]
    assert (tmp_path / "live" / "control" / "checkpoint.pt").exists(), "the policy resumes from the snapshot"
    assert not (tmp_path / "live" / "clips.npz").exists(), "live jobs train on the mocap files"


def test_train_sh_restores_a_candidate_folder_beside_the_shipped_one(tmp_path):
    """MODEL_DIR: a synthesizer still training (models/candidates/<name>, here a copy of the
    shipped one) restores and resumes the same way, from its own folder; the panel does not
    list a candidate as a bundled synthesizer."""
    from rfc_blender.bundled import synthesizers

    models = tmp_path / "models"
    models.mkdir()
    (models / "cmu_locomotion").symlink_to(MODEL, target_is_directory=True)
    candidate = models / "candidates" / "mine"
    for stage in ("kinematic", "control"):
        shutil.copytree(MODEL / stage, candidate / stage)
    (tmp_path / "mocap").mkdir()
    (tmp_path / "mocap" / "35_01.bvh").write_text("HIERARCHY\n")
    env = {"PATH": "/usr/bin:/bin", "LIVE": str(tmp_path / "live"), "MOCAP": str(tmp_path / "mocap"),
           "MODEL_DIR": str(candidate)}
    proc = subprocess.run(["bash", MODEL / "train.sh", "restore"], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert f"restoring {tmp_path / 'live' / 'control'} from {candidate / 'control'}" in proc.stdout
    assert (tmp_path / "live" / "control" / "checkpoint.pt").exists()
    kinematic = json.loads((tmp_path / "live" / "kinematic" / "config.json").read_text())
    assert kinematic["data"]["loop_short_clips"] is True
    assert list(synthesizers(str(models))) == ["cmu_locomotion"]
    assert list(synthesizers()) == ["cmu_locomotion"]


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
                                    "sampler": {"backend": "local", "workers": 1}, "evaluation": {"seconds": 2},
                                    "ppo": TINY_DUAL_PPO}))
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
        "best.json", "best.pt", "checkpoint.json", "checkpoint.pt", "config.json", "evals.jsonl", "policy.json",
        "policy.pt", "progress.jsonl", "status.json"]  # best.pt: what synthesis plays (its fewest falls)
    proc = core("train-dual", "--resume", "--job-dir", moved / "control", "--iterations", 3, "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((moved / "control" / "policy.json").read_text())["iteration"] == 3
    proc = core("synthesize", moved / "control", "--seconds", 1, "--seed", 1, "--out", tmp_path / "r.npz", "--json")
    assert proc.returncode == 0, proc.stderr
    fig = json.loads(proc.stdout.strip().splitlines()[-1])
    assert fig["frames"] == 31 and {"stance_left_pct", "stance_right_pct"} <= set(fig)
