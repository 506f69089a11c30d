"""Shared tiny setups of the kinematic forecasting tests (a few real Bandai clips)."""
import json
import subprocess
import sys

from conftest import ROOT, mocap

BANDAI = "bandai/dataset-2_normal/"
CLIP_NAMES = ["dataset-2_walk_normal_001.bvh", "dataset-2_walk_normal_002.bvh",
              "dataset-2_walk-turn-right_normal_004.bvh", "dataset-2_walk-turn-right_normal_003.bvh"]
TINY_EVAL_SECONDS = 3.0
"""Synthesis a tiny dual job plays at each of its evaluations (core.synthesis.gait_eval)."""
TINY_DUAL_PPO = {"samples_per_iter": 256, "minibatch_size": 128, "epochs": 1}
"""PPO iterations of a tiny dual job: 64 steps of its 4 envs (the tests are about the pipeline)."""
TINY_NETS = {"cvae": {"enc_hidden": 32, "dec_hidden": 48, "mlp_hidden": 32, "z_dim": 8, "batch_size": 16},
             "erd": {"hidden": 32, "batch_size": 16},
             "aclstm": {"hidden": 32, "layers": 2, "batch_size": 16}}


def clip_paths():
    return [str(mocap(BANDAI + n)) for n in CLIP_NAMES]


def tiny_job(model="cvae", **extra):
    """A KinematicJobConfig dict: 4 clips (one walk and one turn held out), tiny networks."""
    return {"model": model, "data": {"clips": clip_paths(), "stride": 3}, model: TINY_NETS[model],
            "steps_per_iteration": 4, **extra}


def core(*args, timeout=300):
    """`python -m core ARGS` from the repo root, output captured."""
    return subprocess.run([sys.executable, "-m", "core", *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


def train_tiny_dual(root):
    """A real, tiny dual-policy model under `root`: CVAE (2 iterations) then the control
    policy (2 iterations, 4 envs); returns the control job folder."""
    cfg = root / "tiny.json"
    cfg.write_text(json.dumps({"cvae": TINY_NETS["cvae"], "steps_per_iteration": 4, "data": {"stride": 3}}))
    kin = root / "cvae"
    proc = core("train-kinematic", "--clips", *clip_paths(), "--model", "cvae", "--config", cfg, "--iterations", 2,
                "--job-dir", kin)
    assert proc.returncode == 0, proc.stderr
    dual = root / "control"
    dual_cfg = root / "control.json"  # a short evaluation: the tiny job's falls, not a crowd's
    dual_cfg.write_text(json.dumps({"kinematic": str(kin), "evaluation": {"seconds": TINY_EVAL_SECONDS},
                                    "ppo": TINY_DUAL_PPO}))
    proc = core("train-dual", dual_cfg, "--job-dir", dual, "--iterations", 2, "--envs", 4, "--threads", 1)
    assert proc.returncode == 0, proc.stderr
    return dual
