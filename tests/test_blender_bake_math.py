"""bake_math, plot and jobs without Blender: the pose keys reproduce simulated body poses
through a numpy model of Blender's pose evaluation; arrows; the curve PNG; job states."""
import json
import os
import sys
import zlib

import numpy as np
import pytest

from blender.runner import ROOT

if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from core.rotations import axis_angle_matrix, matrix_to_quat, quat_to_matrix  # noqa: E402
from rfc_blender import bake_math, jobs, plot, png  # noqa: E402
from test_blender_rig_math import _blender_fk, _random_rotation  # noqa: E402


def test_pose_keys_put_bodies_where_the_simulation_had_them():
    rng = np.random.default_rng(0)
    # bones: 0 above the pelvis (static), 1 pelvis, 2 spine, 3 merged into spine, 4 arm
    names = ["top", "pelvis", "spine", "merged", "arm"]
    parents = [-1, 0, 1, 2, 3]
    heads = rng.normal(size=(5, 3))
    rest = np.tile(np.eye(4), (5, 1, 1))
    rest[:, :3, :3] = _random_rotation(rng, 5)
    rest[:, :3, 3] = heads
    world = np.eye(4)
    world[:3, :3] = 1.3 * axis_angle_matrix([0.3, 0.4, 0.5] / np.linalg.norm([0.3, 0.4, 0.5]), 0.9)
    world[:3, 3] = [0.2, -0.5, 1.0]
    bodies = ["pelvis", "spine", "arm"]
    f = 6
    rot = _random_rotation(rng, f * 3).reshape(f, 3, 3, 3)
    pos = rng.normal(size=(f, 3, 3))
    quats, locs = bake_math.pose_keys(names, parents, rest, bodies, pos, matrix_to_quat(rot), world)
    posed = world @ _blender_fk(rest, parents, quats, locs)  # world bone matrices (F, J, 4, 4)
    w_rot = world[:3, :3] / 1.3
    for b, j in zip(range(3), (1, 2, 4)):
        np.testing.assert_allclose(posed[:, j, :3, 3], pos[:, b], atol=1e-9)
        np.testing.assert_allclose(posed[:, j, :3, :3] / 1.3, rot[:, b] @ w_rot @ rest[j, :3, :3], atol=1e-9)
    np.testing.assert_allclose(quats[:, [0, 3]], np.broadcast_to([1.0, 0, 0, 0], (f, 2, 4)), atol=1e-9)
    np.testing.assert_allclose(locs[:, [0, 3]], 0.0, atol=1e-9)


def test_arrow_keys_point_along_the_force_and_hide_when_small():
    force = np.array([[[0.0, 0.0, 50.0]], [[0.0, 0.0, -20.0]], [[30.0, 40.0, 0.0]], [[0.0, 0.0, 1e-6]]])
    point = np.arange(12.0).reshape(4, 1, 3)
    loc, quat, scale = bake_math.arrow_keys(force, point, newtons_per_metre=100.0)
    np.testing.assert_array_equal(loc, point)
    z = quat_to_matrix(quat)[..., :, 2]
    for k in range(3):
        np.testing.assert_allclose(z[k, 0], force[k, 0] / np.linalg.norm(force[k, 0]), atol=1e-9)
    np.testing.assert_allclose(scale[:3, 0, 2], [0.5, 0.2, 0.5])
    np.testing.assert_array_equal(scale[3, 0], [0.0, 0.0, 0.0])


def test_curve_png_is_a_valid_image(tmp_path):
    img = plot.curve_image([(0, 1.0), (100, 3.0), (200, None), (300, 2.0)], 64, 32)
    assert img.shape == (32, 64, 4) and (img == plot.LINE).all(axis=-1).sum() > 30
    path = png.write_png(tmp_path / "c.png", img)
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and int.from_bytes(data[16:20], "big") == 64
    idat = data[data.index(b"IDAT") + 4:data.index(b"IEND") - 8]
    assert len(zlib.decompress(idat)) == 32 * (1 + 64 * 4)


def test_job_states_from_disk(tmp_path):
    job = tmp_path / "job"
    job.mkdir()
    (job / "job.json").write_text(json.dumps({"budget": {"minutes": 2.0}}))
    info = jobs.JobInfo(job)
    assert info.state == jobs.FAILED and "never started" in info.message
    (job / "worker.pid").write_text(f"{os.getpid()}\n")
    info.refresh()
    assert info.state == jobs.STARTING
    (job / "status.json").write_text(json.dumps({"state": "running", "pid": os.getpid()}))
    with open(job / "progress.jsonl", "w") as fh:
        fh.write(json.dumps({"iteration": 1, "samples": 100, "wall_s": 30.0, "imitation_return": 2.0, "eta_s": 90}) + "\n")
        fh.write('{"iteration": 2, "torn')
    info.refresh()
    assert info.state == jobs.RUNNING and len(info.records) == 1 and abs(info.fraction - 0.25) < 1e-9
    assert info.eta_s == 90 and "ETA 1:30" in info.summary_line()
    # past its minutes, a job with max_minutes is in overtime (its clip not yet played whole)
    (job / "job.json").write_text(json.dumps({"budget": {"minutes": 2.0, "max_minutes": 5.0}}))
    with open(job / "progress.jsonl", "w") as fh:
        fh.write(json.dumps({"iteration": 9, "samples": 900, "wall_s": 150.0, "imitation_return": 2.0}) + "\n")
    assert abs(jobs.JobInfo(job).fraction - 0.5) < 1e-9
    (job / "status.json").write_text(json.dumps({"state": "failed", "pid": os.getpid(), "error": "boom"}))
    info.refresh()
    assert info.state == jobs.FAILED and info.message == "boom" and not info.can_resume
    assert [j.name for j in jobs.scan(tmp_path)] == ["job"]


def test_last_error_finds_the_telling_line():
    log = "$ python -m core train\nTraceback (most recent call last):\n  File x\nModuleNotFoundError: No module named 'mujoco'\n"
    assert "lacks the module 'mujoco'" in jobs._last_error(log)
    assert jobs._last_error("noise\nerror: the job config needs 'clip'\n") == "error: the job config needs 'clip'"


def test_job_config_merges_overrides():
    cfg = jobs.job_config("m.npz", mode="explicit", explicit_bodies=["a"], minutes=3,
                          overrides={"env": {"num_envs": 2}, "seed": 4})
    assert cfg["env"] == {"residual_mode": "explicit", "explicit_bodies": ["a"], "num_envs": 2}
    assert cfg["budget"] == {"minutes": 3.0} and cfg["seed"] == 4
    assert jobs.job_config("m.npz", iterations=5)["budget"] == {"iterations": 5}


def test_job_config_leaves_the_kind_of_motion_to_the_engine_unless_one_is_chosen():
    assert "motion" not in jobs.job_config("m.npz")  # "auto": core.motion_kind decides
    assert jobs.job_config("m.npz", motion="run")["motion"] == "run"
    assert jobs.job_config("m.npz", mode="explicit", motion="general")["motion"] == "general"
    for mode in ("explicit", "off"):
        with pytest.raises(ValueError, match=f"needs RFC-Implicit, not '{mode}'"):
            jobs.job_config("m.npz", mode=mode, motion="run")
