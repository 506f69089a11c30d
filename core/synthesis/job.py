"""The control-policy job of dual-policy control: config, and what it builds.

Config JSON (unknown keys are errors):
    {"kinematic": "jobs/cvae", "segments": 5, "env": {EnvConfig}, "reward_preset": "ballet-paper",
     "reward": {...}, "ppo_preset": "fast", "ppo": {...}, "budget": {...}, "seed": 0,
     "sampler": {"backend": "local" | "processes" | "ray", "workers": 1, "address": null},
     "evaluation": {"interval_s": 300, "seconds": 120, "seed": 0, "seeds": [0, 1]}}
     (sampler: core.sampling; no section: one worker process per env.num_threads when 2 or
     more. evaluation: core.synthesis.gait_eval, the synthesis played to keep the best policy
     and, with reward.w_residual_max, to move the residual weight: up by reward.residual_step
     after an evaluation without a fall that leans on more than reward.residual_target of
     body weight, down otherwise; core.jobs.curriculum)
The clips, their skeleton and the train/test split are the kinematic model's. A relative
`kinematic` is taken from the job folder and kept relative in its config.json, so a model
folder holding both jobs (models/cmu_locomotion/) can move as a whole.
"""
import dataclasses
import functools
import os

import mujoco
import numpy as np

from ..config_util import ConfigError, from_dict
from ..training import NEW_JOB_ENV_DEFAULTS, JobMethods
from ..envs.config import EnvConfig, reward_config
from ..jobs import Budget
from ..jobs.curriculum import check_has_evaluations
from ..ppo.config import ppo_config
from ..sampling import EnvShards, SamplerConfig
from ..sampling.config import sampler_from_config
from .gait_eval import GaitEvaluationConfig

DUAL_REWARD_PRESET = "dual"
"""The paper's weights plus the forecast's path and heading and a regularizer that does not
saturate (core.envs.config.REWARD_PRESETS); "ballet-paper" is the paper's reward exactly."""
DUAL_IMPLICIT_YAW_TORQUE = False
"""New dual jobs drop the root's residual torque about the vertical (env.implicit_yaw_torque):
with it, a Bandai dual policy turned left ~1.4 rad/s whatever its forecasts did; trained on
without it, 0.56 rad/s with no more falls (README). Saved jobs without the key had it (the
paper's 6-D root wrench)."""
TOP_KEYS = {"kinematic", "segments", "env", "reward_preset", "reward", "ppo_preset", "ppo", "budget", "seed",
            "sampler", "evaluation", "torque_scale"}


@dataclasses.dataclass
class DualJob(JobMethods):
    kinematic: str
    segments: int
    env: EnvConfig
    reward_preset: str
    reward: object
    ppo_preset: str
    ppo: object
    budget: Budget
    seed: int
    sampler: SamplerConfig = dataclasses.field(default_factory=SamplerConfig)
    evaluation: GaitEvaluationConfig = dataclasses.field(default_factory=GaitEvaluationConfig)
    torque_scale: float = 1.0
    """Multiplies the torque limits of the kinematic model's humanoid (humanoid.torque_scale of
    an imitation job; the humanoid is the kinematic job's, so the control job scales it)."""

    @property
    def kinematic_dir(self):
        """The kinematic job's folder, absolute (`kinematic` as written may be relative to the
        job folder, `job_dir`: set by resolve_dual, not part of the config)."""
        return os.path.normpath(os.path.join(getattr(self, "job_dir", None) or os.getcwd(), self.kinematic))


def resolve_dual(raw, saved=False, job_dir=None):
    """A DualJob from a config dict; saved: it is a job folder's config.json, whose missing keys
    mean what they meant when it was written; job_dir: the folder a relative `kinematic` is
    from (None: the working directory, made absolute)."""
    if not isinstance(raw, dict):
        raise ConfigError("the dual-policy job config must be a JSON object")
    unknown = sorted(set(raw) - TOP_KEYS)
    if unknown:
        raise ConfigError(f"unknown setting(s) {', '.join(map(repr, unknown))}; known: {', '.join(sorted(TOP_KEYS))}")
    if not raw.get("kinematic"):
        raise ConfigError("the job needs 'kinematic': a trained kinematic policy (python -m core train-kinematic)")
    seed = int(raw.get("seed", 0))
    ppo = dict(raw.get("ppo") or {})
    ppo.setdefault("seed", seed)
    env = dict(raw.get("env") or {})
    env.setdefault("implicit_yaw_torque", True if saved else DUAL_IMPLICIT_YAW_TORQUE)
    env = {**({} if saved else NEW_JOB_ENV_DEFAULTS), **env}
    env = from_dict(EnvConfig, env, "env")
    kinematic = raw["kinematic"] if job_dir else os.path.abspath(raw["kinematic"])
    job = DualJob(kinematic=kinematic, segments=int(raw.get("segments", 5)), env=env,
                  reward_preset=raw.get("reward_preset", DUAL_REWARD_PRESET),
                  reward=reward_config(raw.get("reward_preset", DUAL_REWARD_PRESET), **(raw.get("reward") or {})),
                  ppo_preset=raw.get("ppo_preset", "fast"), ppo=ppo_config(raw.get("ppo_preset", "fast"), **ppo),
                  budget=from_dict(Budget, raw.get("budget") or {"minutes": 10.0}, "budget"), seed=seed,
                  sampler=sampler_from_config(raw.get("sampler"), env, saved),
                  evaluation=from_dict(GaitEvaluationConfig, raw.get("evaluation") or {}, "evaluation"),
                  torque_scale=_torque_scale(raw.get("torque_scale", 1.0)))
    check_has_evaluations(job.reward, job.evaluation)
    job.job_dir = os.path.abspath(job_dir) if job_dir else None
    return job


def _torque_scale(value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 or value > 10:
        raise ConfigError(f"torque_scale: expected a number above 0 and at most 10, got {value!r}")
    return float(value)


def load_dual_job(job_dir):
    """The DualJob of a train-dual job folder (its config.json)."""
    from ..jobs.files import read_json

    return resolve_dual(read_json(os.path.join(job_dir, "config.json")), saved=True, job_dir=job_dir)


@dataclasses.dataclass
class DualProblem:
    humanoid: object
    clips: object
    train: list
    test: list
    forecaster: object
    lift_m: float


def floor_lift(humanoid, clips):
    """Metres to add to the data's heights so that feet meet the floor (mean over clips' first frames)."""
    from ..reference import lowest_geom_z

    data = mujoco.MjData(humanoid.model)
    lows = []
    for q in clips.qpos:
        data.qpos[:] = q[0]
        mujoco.mj_kinematics(humanoid.model, data)
        lows.append(lowest_geom_z(humanoid.model, data))
    return -float(np.mean(lows))


def build_dual(job):
    """The humanoid, clips (the kinematic model's), split, forecaster and floor lift of a job."""
    from ..humanoid import scale_torque_limits
    from ..kinematic.model_data import model_clips
    from ..kinematic.models import load_forecaster

    fc = load_forecaster(job.kinematic_dir)
    clips = model_clips(fc)  # as the model saw them (a shipped model: from its packed clips.npz)
    scale_torque_limits(clips.humanoid, job.torque_scale)
    train_names = set(fc.meta.get("train_clips") or clips.names)
    train = [i for i, n in enumerate(clips.names) if n in train_names]
    test = [i for i in range(len(clips.names)) if i not in train]
    return DualProblem(clips.humanoid, clips, train, test, fc, floor_lift(clips.humanoid, clips))


def dual_env_shards(job, problem):
    """The job's training envs as an EnvShards recipe (what the sampler splits into workers)."""
    return EnvShards(functools.partial(make_dual_env, job, problem), num_envs=job.env.num_envs, seed=job.seed,
                     threaded=True, num_threads=job.env.num_threads)


def make_dual_env(job, problem, num_envs=None, segments=None, seed=None, **env_overrides):
    from .dual_env import DualEnv

    cfg = dataclasses.replace(job.env, **({"num_envs": num_envs} if num_envs else {}), **env_overrides)
    return DualEnv(problem.humanoid, problem.clips, problem.train, problem.forecaster, cfg, job.reward,
                   seed=job.seed if seed is None else seed,
                   segments=job.segments if segments is None else segments, lift_m=problem.lift_m)
