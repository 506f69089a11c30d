"""Short cyclic clips extended by their best cycle (core.kinematic.loops) for CVAE windows."""
import types

import numpy as np

from conftest import mocap
from core.kinematic.dataset import Windows, load_clips
from core.kinematic.loops import find_seam, loop_clip
from core.kinematic.poses import PoseLayout, features, yaw_quat

FPS = 30.0


def cyclic_qpos(frames, period=22, speed=3.0, yaw_rate=0.2, n_hinges=6):
    """A run-like clip: hinges swing with `period` frames, the root bobs twice a period and
    moves forward at `speed` m/s while turning at `yaw_rate` rad/s."""
    t = np.arange(frames) / FPS
    phase = 2 * np.pi * np.arange(frames) / period
    h = yaw_rate * t
    q = np.zeros((frames, 7 + n_hinges))
    step = speed / FPS * np.stack([np.cos(h), np.sin(h)], axis=1)
    q[:, 0:2] = np.cumsum(step, axis=0)
    q[:, 2] = 1.0 + 0.03 * np.sin(2 * phase)
    q[:, 3:7] = yaw_quat(h)
    q[:, 7:] = 0.6 * np.sin(phase[:, None] + np.arange(n_hinges)[None, :])
    return q


def seam_step_ratio(f, stop):
    """Largest feature step across the seam (frames stop..stop+1), in units of each feature's mean step."""
    step = np.abs(np.diff(f, axis=0))
    typical = step[:stop].mean(axis=0) + 1e-6
    return float(np.max(step[stop - 1:stop + 2] / typical))


def test_a_cyclic_clip_loops_on_its_period_and_keeps_its_pace_and_turning():
    q = cyclic_qpos(40)
    looped, seam = loop_clip(q, FPS, min_frames=120)
    assert seam is not None and seam.stop - seam.start == 22 and seam.error < 0.05 and seam.ratio < 0.05
    assert looped.shape == (120, q.shape[1])
    np.testing.assert_array_equal(looped[:seam.stop + 1], q[:seam.stop + 1])  # the clip's own frames untouched
    lay = PoseLayout.for_nq(q.shape[1])
    f = features(looped, FPS)
    np.testing.assert_allclose(np.linalg.norm(f[:, lay.vel][:, :2], axis=1), 3.0, rtol=1e-3)
    np.testing.assert_allclose(f[2:, lay.yaw_rate], 0.2, atol=1e-3)
    np.testing.assert_allclose(f[:, lay.hinges], 0.6 * np.sin(2 * np.pi * np.arange(120)[:, None] / 22
                                                             + np.arange(6)[None, :]), atol=1e-6)
    # the path carries on: the root keeps moving away from where the clip ended
    assert np.linalg.norm(looped[-1, :2] - q[-1, :2]) > 2.0


def test_the_seam_s_mismatch_is_ramped_out_so_every_repetition_joins_the_last():
    rng = np.random.default_rng(0)
    q = cyclic_qpos(45)
    q[:, 7:] += rng.normal(scale=0.02, size=q[:, 7:].shape)  # no frame matches another exactly
    looped, seam = loop_clip(q, FPS, min_frames=150)
    assert seam is not None and seam.error > 0
    f = features(looped, FPS)
    period = seam.stop - seam.start
    for k in range(3):  # each join of one repetition to the next is as smooth as the clip's own steps
        assert seam_step_ratio(f, seam.stop + k * period) < 6.0


def test_a_clip_that_does_not_repeat_or_is_long_enough_stays_as_it_is():
    rng = np.random.default_rng(1)
    drift = cyclic_qpos(60, period=1000, yaw_rate=0.0)  # speeding up, rising, hinges wandering: no cycle
    drift[:, 0] += np.cumsum(np.linspace(0, 0.2, 60))
    drift[:, 2] += np.linspace(0, 0.3, 60)
    drift[:, 7:] = np.cumsum(rng.normal(scale=0.2, size=drift[:, 7:].shape), axis=0)
    same, seam = loop_clip(drift, FPS, min_frames=120)
    assert seam is None and np.array_equal(same, drift)
    long, seam = loop_clip(cyclic_qpos(130), FPS, min_frames=120)
    assert seam is None and long.shape[0] == 130
    assert find_seam(features(cyclic_qpos(10), FPS), FPS) is None  # shorter than the shortest cycle


def test_windows_come_from_a_looped_short_clip_only_when_asked():
    qs = [cyclic_qpos(200, period=33, speed=1.2), cyclic_qpos(40)]
    data = types.SimpleNamespace(feats=[features(q, FPS).astype(np.float32) for q in qs], qpos=qs, fps=FPS,
                                 names=["walk.bvh", "run.bvh"])
    plain = Windows.from_clips(data, [0, 1], past=30, future=60)
    assert plain.skipped == ["run.bvh"] and set(plain.clip) == {0}
    looped = Windows.from_clips(data, [0, 1], past=30, future=60, loop_short=True)
    assert looped.skipped == [] and list(looped.looped) == ["run.bvh"]
    assert int((looped.clip == 1).sum()) == 31  # past + future + 1 s of frames: 31 windows
    assert len(looped) == len(plain) + 31


def test_the_cmu_runs_loop_at_their_stride_and_pace():
    data = load_clips([str(mocap(f"cmu_locomotion/{n}.bvh")) for n in ("35_17", "35_22", "35_26")])
    w = Windows.from_clips(data, [0, 1, 2], past=30, future=60, loop_short=True)
    assert sorted(w.looped) == ["35_17.bvh", "35_22.bvh", "35_26.bvh"] and not w.skipped
    lay = data.layout
    for i, name in enumerate(data.names):
        seam = w.looped[name]
        assert 19 <= seam.stop - seam.start <= 25  # a run's stride: 0.63-0.83 s
        mine = w.frames[w.starts[w.clip == i][0]:][:120]
        pace = np.linalg.norm(mine[:, lay.vel][:, :2], axis=1).mean()
        own = np.linalg.norm(data.feats[i][:, lay.vel][:, :2], axis=1).mean()
        assert abs(pace - own) / own < 0.1, (name, pace, own)


def test_a_cvae_job_with_loop_short_clips_trains_on_the_run_and_says_so(tmp_path):
    from core.config_util import from_dict
    from core.jobs import Budget
    from core.kinematic.models import KinematicJobConfig, load_forecaster
    from core.kinematic.train import train_kinematic
    from kinematic_fixtures import TINY_NETS

    names = ["35_02", "35_03", "35_17", "35_04"]  # 35_17: a 41-frame run; 35_04 held out
    clips = [str(mocap(f"cmu_locomotion/{n}.bvh")) for n in names]
    data = load_clips(clips)
    jobs = {}
    for loop in (False, True):
        job = from_dict(KinematicJobConfig, {"model": "cvae", "cvae": TINY_NETS["cvae"], "steps_per_iteration": 2,
                                             "data": {"clips": clips, "test_clips": ["35_04.bvh"],
                                                      "loop_short_clips": loop}})
        train_kinematic(job, Budget(iterations=1), tmp_path / str(loop), data=data)
        jobs[loop] = load_forecaster(tmp_path / str(loop)).meta
    assert jobs[False]["skipped_short"] == ["35_17.bvh"] and not jobs[False]["looped_short"]
    assert jobs[True]["skipped_short"] == [] and list(jobs[True]["looped_short"]) == ["35_17.bvh"]
    assert jobs[True]["train_windows"] == jobs[False]["train_windows"] + 31


def test_new_cli_jobs_loop_short_clips_and_saved_ones_resume_as_they_were(tmp_path):
    import argparse
    import json

    from core.commands.train_kinematic import raw_config

    clip = str(mocap("cmu_locomotion/35_17.bvh"))
    args = dict(clips=[clip], asf=None, config=None, model=None, seed=None, threads=None, steps_per_iteration=None,
                minutes=1.0, iterations=None, windows=None)
    new = tmp_path / "new"
    assert raw_config(argparse.Namespace(**args, job_dir=str(new), resume=False))["data"]["loop_short_clips"] is True
    given = tmp_path / "given.json"  # the add-on's stage config: written once, given again on every resume
    given.write_text(json.dumps({"data": {"clips": [clip]}}))
    for made_with, job in ((True, tmp_path / "made_now"), (False, tmp_path / "made_before")):
        job.mkdir()
        saved = {"data": {"clips": [clip], **({"loop_short_clips": True} if made_with else {})}}
        (job / "config.json").write_text(json.dumps(saved))
        resumed = raw_config(argparse.Namespace(**dict(args, config=str(given)), job_dir=str(job), resume=True))
        assert resumed["data"]["loop_short_clips"] is made_with
    off = tmp_path / "off.json"
    off.write_text(json.dumps({"data": {"clips": [clip], "loop_short_clips": False}}))
    assert raw_config(argparse.Namespace(**dict(args, config=str(off)), job_dir=str(new), resume=False))["data"][
        "loop_short_clips"] is False
