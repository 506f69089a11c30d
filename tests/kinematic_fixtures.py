"""Shared tiny setups of the kinematic forecasting tests (a few real Bandai clips)."""
from conftest import mocap

BANDAI = "bandai/dataset-2_normal/"
CLIP_NAMES = ["dataset-2_walk_normal_001.bvh", "dataset-2_walk_normal_002.bvh",
              "dataset-2_walk-turn-right_normal_004.bvh", "dataset-2_walk-turn-right_normal_003.bvh"]
TINY_NETS = {"cvae": {"enc_hidden": 32, "dec_hidden": 48, "mlp_hidden": 32, "z_dim": 8, "batch_size": 16},
             "erd": {"hidden": 32, "batch_size": 16},
             "aclstm": {"hidden": 32, "layers": 2, "batch_size": 16}}


def clip_paths():
    return [str(mocap(BANDAI + n)) for n in CLIP_NAMES]


def tiny_job(model="cvae", **extra):
    """A KinematicJobConfig dict: 4 clips (one walk and one turn held out), tiny networks."""
    return {"model": model, "data": {"clips": clip_paths(), "stride": 3}, model: TINY_NETS[model],
            "steps_per_iteration": 4, **extra}
