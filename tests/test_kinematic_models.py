"""CVAE, ERD and acLSTM: tiny real training on Bandai clips, sampling, forecast shapes."""
import json

import numpy as np
import pytest
import torch

from core.config_util import ConfigError, from_dict
from core.jobs import Budget, read_progress
from core.kinematic.dataset import load_clips
from core.kinematic.models import KinematicJobConfig, forecast_qpos, load_forecaster
from core.kinematic.train import train_kinematic
from kinematic_fixtures import TINY_NETS, clip_paths, tiny_job

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def data():
    return load_clips(clip_paths())


def test_cvae_loss_goes_down_and_samples(tmp_path, data):
    job = from_dict(KinematicJobConfig, tiny_job("cvae", steps_per_iteration=6))
    r = train_kinematic(job, Budget(iterations=5), tmp_path / "cvae", data=data)
    assert r.state == "done" and r.iteration == 5
    recs = read_progress(tmp_path / "cvae")
    assert [x["iteration"] for x in recs] == [1, 2, 3, 4, 5]
    assert recs[-1]["windows"] == 5 * 6 * 16
    assert recs[-1]["loss"] < 0.7 * recs[0]["loss"], [x["loss"] for x in recs]
    assert recs[-1]["kl"] >= 0 and recs[-1]["test_loss"] is not None
    fc = load_forecaster(tmp_path / "cvae")
    assert fc.stochastic and fc.meta["test_clips"] and not set(fc.meta["test_clips"]) & set(fc.meta["train_clips"])
    past = data.feats[0][None, :30].repeat(3, axis=0)
    a, b, c = fc(past, 4, seed=1), fc(past, 4, seed=1), fc(past, 4, seed=2)
    assert a.shape == (4, 3, 60, data.layout.dim)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-4
    assert np.abs(a[0] - a[1]).max() > 1e-4  # samples of one call differ too
    q = forecast_qpos(fc, data.qpos[2][:30], n_samples=2, seed=3)  # world qpos for the control policy
    assert q.shape == (2, 60, data.layout.nq) and np.isfinite(q).all()
    assert np.linalg.norm(q[:, 0, :2] - data.qpos[2][29, :2], axis=1).max() < 0.2  # continues from the past
    np.testing.assert_allclose(np.linalg.norm(q[..., 3:7], axis=-1), 1.0, atol=1e-9)


@pytest.mark.parametrize("model", ["erd", "aclstm"])
def test_baselines_train_and_forecast(tmp_path, data, model):
    job = from_dict(KinematicJobConfig, tiny_job(model, steps_per_iteration=3))
    r = train_kinematic(job, Budget(iterations=2), tmp_path / model, data=data)
    assert r.iteration == 2
    fc = load_forecaster(tmp_path / model)
    assert not fc.stochastic
    past = np.stack([data.feats[0][:30], data.feats[1][10:40]])
    out = fc(past, 10, seed=0)
    assert out.shape == (1, 2, 60, data.layout.dim) and np.isfinite(out).all()
    np.testing.assert_array_equal(out, fc(past, 10, seed=5))


def test_resume_refuses_changed_settings(tmp_path, data):
    job = from_dict(KinematicJobConfig, tiny_job("erd", steps_per_iteration=1))
    train_kinematic(job, Budget(iterations=1), tmp_path / "j", data=data)
    with pytest.raises(FileExistsError):
        train_kinematic(job, Budget(iterations=1), tmp_path / "j", data=data)
    other = from_dict(KinematicJobConfig, tiny_job("erd", steps_per_iteration=1, seed=7))
    with pytest.raises(ConfigError, match="seed"):
        train_kinematic(other, Budget(iterations=2), tmp_path / "j", resume=True, data=data)
    with pytest.raises(ConfigError, match="unknown"):
        from_dict(KinematicJobConfig, {"modle": "erd"})


def test_cvae_past_noise_only_in_training(data):
    """cvae.past_noise perturbs the past of training windows (seeded), never a forecast's."""
    from core.kinematic.cvae import CVAE, CVAEConfig

    cfg = from_dict(KinematicJobConfig, tiny_job("cvae")).cvae
    dim = data.layout.dim
    noisy, clean = (CVAE(dim, 30, 60, CVAEConfig(**{**cfg.__dict__, "past_noise": n})) for n in (0.5, 0.0))
    clean.load_state_dict(noisy.state_dict())
    window = torch.from_numpy(np.asarray(data.feats[0][None, :90], np.float32))
    loss = lambda m: m.loss(window, torch.Generator().manual_seed(0))[0].item()  # noqa: E731
    noisy.train(), clean.train()
    assert loss(noisy) == loss(noisy) and abs(loss(noisy) - loss(clean)) > 1e-3
    noisy.eval(), clean.eval()
    assert loss(noisy) == pytest.approx(loss(clean), rel=1e-6)  # the test loss sees the clean past
    past = window[:, :30]
    f_noisy = noisy.forecast(past, 2, torch.Generator().manual_seed(1))
    torch.testing.assert_close(f_noisy, clean.forecast(past, 2, torch.Generator().manual_seed(1)))
    with pytest.raises(ConfigError, match="past_noise"):
        from_dict(KinematicJobConfig, tiny_job("cvae", cvae={**TINY_NETS["cvae"], "past_noise": -0.1}))


def test_a_mirrored_dataset_trains_on_both_sides_of_every_clip(tmp_path, data):
    """data.mirror: the training windows are each clip's and its mirror image's, the held-out
    ones as they are; the normalizer is fit on both, so a mirrored past is as familiar as its
    original. A skeleton whose rest pose is not symmetric (Bandai's) is refused, saying why
    (and a job folder says it failed)."""
    from conftest import mocap
    from core.kinematic.dataset import DataConfig, DatasetError, Windows, split_clips
    from core.kinematic.mirror import Mirror

    paths = [str(mocap(f"cmu_locomotion/{n}.bvh")) for n in ("35_02", "35_03", "35_06")]
    cmu = load_clips(paths)
    raw = {"model": "cvae", "cvae": TINY_NETS["cvae"], "steps_per_iteration": 3,
           "data": {"clips": paths, "stride": 3, "test_clips": ["35_06.bvh"], "mirror": True}}
    job = from_dict(KinematicJobConfig, raw)
    r = train_kinematic(job, Budget(iterations=2), tmp_path / "mirrored", data=cmu)
    assert r.state == "done"
    fc = load_forecaster(tmp_path / "mirrored")
    train, test = split_clips(cmu.names, job.data)
    assert [cmu.names[i] for i in test] == ["35_06.bvh"] and fc.meta["test_clips"] == ["35_06.bvh"]
    plain = Windows.from_clips(cmu, train, 30, 60, stride=3)
    assert fc.meta["train_windows"] == 2 * len(plain) and fc.meta["mirrored_windows"] == len(plain)
    mirror = Mirror.of(cmu.humanoid, [cmu.feats[i] for i in train])
    both = np.concatenate([cmu.feats[i] for i in train] + [mirror(cmu.feats[i]) for i in train])
    np.testing.assert_allclose(fc.normalizer.mean, both.mean(axis=0), rtol=1e-4, atol=1e-5)
    assert DataConfig().mirror is False  # a job saved before the setting resumes as it was made

    with pytest.raises(DatasetError, match="data.mirror: cannot mirror .*not left-right symmetric"):
        train_kinematic(from_dict(KinematicJobConfig, dict(tiny_job("cvae"), data={"clips": clip_paths(), "mirror": True})),
                        Budget(iterations=1), tmp_path / "bandai", data=data)
    assert json.loads((tmp_path / "bandai" / "status.json").read_text())["state"] == "failed"
