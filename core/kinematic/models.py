"""The model registry, the job config, and a trained forecaster loaded from its job directory.

    job = from_dict(KinematicJobConfig, {"model": "cvae", "data": {"clips": [...]}})
    net = make_model(job, dim)                  # CVAE | ERD | ACLSTM (nn.Module)
    fc = load_forecaster(job_dir)               # Forecaster
    fc(past_feats (B, p, D), n_samples, seed)   # -> (S, B, f, D) features (S = 1 if deterministic)
    forecast_qpos(fc, past_qpos (p, nq), n, seed)  # -> (S, f, nq) world qpos (for the control policy)

Every model has loss(window (B, p + f, D), generator) -> (loss, {term: float}) and
forecast(past (B, p, D), n_samples, generator) -> (S, B, f, D), on normalized features.
"""
import dataclasses
import pathlib

import numpy as np
import torch

from ..config_util import ConfigError, to_dict
from .aclstm import ACLSTM, ACLSTMConfig
from .cvae import CVAE, CVAEConfig
from .dataset import DataConfig, Normalizer
from .erd import ERD, ERDConfig
from .poses import PoseLayout

MODELS = {"cvae": CVAE, "erd": ERD, "aclstm": ACLSTM}
MODEL_FILE, MODEL_META = "model.pt", "model.json"
FORMAT = 1


@dataclasses.dataclass
class KinematicJobConfig:
    """A kinematic forecaster's training job (the budget is given separately, core.jobs.Budget)."""

    model: str = "cvae"
    """Which forecaster: cvae (the paper's kinematic policy), erd or aclstm (baselines)."""
    data: DataConfig = dataclasses.field(default_factory=DataConfig)
    """Clips, split and windows."""
    cvae: CVAEConfig = dataclasses.field(default_factory=CVAEConfig)
    """Settings of the CVAE (used when model = cvae)."""
    erd: ERDConfig = dataclasses.field(default_factory=ERDConfig)
    """Settings of ERD (used when model = erd)."""
    aclstm: ACLSTMConfig = dataclasses.field(default_factory=ACLSTMConfig)
    """Settings of acLSTM (used when model = aclstm)."""
    seed: int = 0
    """Seed of the weights, the batches and the latent noise."""
    steps_per_iteration: int = 25
    """Gradient steps per iteration (one progress line and one checkpoint per iteration)."""
    num_threads: int = 1
    """torch CPU threads (does not change results' identity on resume)."""

    def __post_init__(self):
        if self.model not in MODELS:
            raise ConfigError(f"KinematicJobConfig.model: {self.model!r}, expected one of {', '.join(MODELS)}")
        if self.steps_per_iteration < 1:
            raise ConfigError("KinematicJobConfig.steps_per_iteration must be >= 1")

    @property
    def net(self):
        """The chosen model's config."""
        return getattr(self, self.model)

    def identity(self):
        """What a resume must match: everything but the other models' settings and the threads."""
        return {"model": self.model, "data": to_dict(self.data), "net": to_dict(self.net), "seed": self.seed,
                "steps_per_iteration": self.steps_per_iteration}


def make_model(job, dim):
    torch.manual_seed(job.seed)
    return MODELS[job.model](dim, job.data.past, job.data.future, job.net)


class Forecaster:
    """A trained model with its normalizer: features in, features out (numpy, float32)."""

    def __init__(self, model, normalizer, meta, name, job_dir="."):
        self.model, self.normalizer, self.meta, self.name = model.eval(), normalizer, meta, name
        self.job_dir = str(job_dir)
        """The folder of its model.pt: relative clip paths in meta["job"]["data"] are from here."""
        self.past, self.future = model.past, model.future
        self.stochastic = bool(model.stochastic)
        self.layout = PoseLayout.for_dim(model.dim)
        self.z_dim = int(model.cfg.z_dim) if self.stochastic else 0
        """Size of the latent code z of a forecast (the CVAE's; 0 for deterministic models)."""

    def __call__(self, past_feats, n_samples=1, seed=0, chunk=512, return_z=False):
        """past_feats (B, p, D) -> (S, B, f, D) features; S = n_samples if stochastic else 1.
        Reproducible per seed; different seeds give different samples (stochastic models).
        return_z: also the latent codes the forecasts were decoded from, (S, B, z_dim)."""
        g = torch.Generator().manual_seed(int(seed))
        x = torch.from_numpy(self.normalizer.encode(np.asarray(past_feats, np.float32)).astype(np.float32))
        n = n_samples if self.stochastic else 1
        outs, zs = [], []
        for i in range(0, x.shape[0], chunk):
            if self.stochastic:
                out, z = self.model.forecast(x[i:i + chunk], n, g, return_z=True)
            else:
                out = self.model.forecast(x[i:i + chunk], n, g)
                z = torch.zeros((n, out.shape[1], 0))
            outs.append(out.numpy())
            zs.append(z.numpy())
        feats = self.normalizer.decode(np.concatenate(outs, axis=1))
        return (feats, np.concatenate(zs, axis=1)) if return_z else feats


def load_forecaster(path):
    """Forecaster from a job directory (its model.pt) or a model.pt path."""
    from .. import config_util

    path = pathlib.Path(path)
    if path.is_dir():
        path = path / MODEL_FILE
    if not path.exists():
        raise ConfigError(f"{path}: no trained kinematic model here (train it with `python -m core train-kinematic`)")
    d = torch.load(path, weights_only=True, map_location="cpu")
    if d.get("format") != FORMAT:
        raise ConfigError(f"{path}: model format {d.get('format')!r}, this version reads {FORMAT}")
    meta = d["meta"]
    job = config_util.from_dict(KinematicJobConfig, meta["job"])
    model = make_model(job, meta["dim"])
    model.load_state_dict(d["model"])
    return Forecaster(model, Normalizer.from_state_dict(d["normalizer"]), meta, name=job.model,
                      job_dir=path.parent.resolve())


def clip_paths(forecaster, held_out=False):
    """The absolute, sorted paths of a trained forecaster's clips (its job's data.clips, the
    relative ones from its folder); held_out: only those its clip-disjoint split kept out of training."""
    from .dataset import expand_clips, job_relative

    paths = expand_clips(job_relative(forecaster.meta["job"]["data"]["clips"], forecaster.job_dir))
    if not held_out:
        return paths
    train = set(forecaster.meta.get("train_clips") or ())
    return [p for p in paths if pathlib.Path(p).name not in train]


def forecast_qpos(forecaster, past_qpos, n_samples=1, seed=0):
    """World-space forecast for the control policy (Alg. 1, line 11): past_qpos (p, nq) at the
    model's rate -> (S, f, nq) qpos continuing from the last past frame's root position and heading.

    The past's first frame has no predecessor, so its velocity features copy the second's
    (training windows had the true one); the other p - 1 frames are exact.
    """
    from .poses import features, root_start, to_qpos

    past_qpos = np.asarray(past_qpos, float)
    fps = forecaster.meta["job"]["data"]["fps"]
    feats = forecaster(features(past_qpos, fps)[None].astype(np.float32), n_samples, seed)[:, 0]
    xy, h = root_start(past_qpos[-1])
    return np.stack([to_qpos(f, fps, xy, h) for f in feats])
