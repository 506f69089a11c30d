"""A training job's config, resolved and checked, and what it builds: clip -> humanoid ->
reference -> environments.

The JSON config of a job (every key optional except `clip`; unknown keys are errors):
    {"clip": "05_06.amc", "asf": "08.asf", "up_axis": "auto", "units": "auto", "fps": null,
     "humanoid": {HumanoidConfig fields}, "env": {EnvConfig fields},
     "reward_preset": "ballet" | "ballet-paper" | "acrobatics", "reward": {RewardConfig overrides},
     "ppo_preset": "fast", "ppo": {PPOConfig overrides},
     "budget": {"samples": N, "minutes": M, "iterations": I}, "seed": 0,
     "sampler": {"backend": "local" | "processes" | "ray", "workers": 1, "address": null,
                 "overlap": true},   (core.sampling; overlap: collect while the update runs)
     "repair": {"enabled": true, "max_joint_speed_deg_s": 1800, "max_gap_s": 0.25},   (core.mocap.repair)
     "evaluation": {"interval_s": 30, "physics_refine": 2},   (ImitationEvaluationConfig: the quality
                                                                 measured while training, and how Bake plays)
     "motion": "auto" | "general" | "run"}   (MOTION_SETTINGS: settings for a kind of motion, under the job's own)
"""
import dataclasses
import functools
import json
import os

from .config_util import ConfigError, from_dict, to_dict
from .envs.config import EnvConfig, reward_config
from .humanoid import HumanoidConfig
from .jobs import Budget
from .jobs.curriculum import check_has_evaluations
from .mocap.repair import RepairConfig
from .ppo.config import ppo_config
from .sampling import EnvShards, SamplerConfig
from .sampling.config import RESUME_FREE, sampler_from_config

TOP_KEYS = {"clip", "asf", "up_axis", "units", "fps", "humanoid", "env", "reward_preset", "reward",
            "ppo_preset", "ppo", "budget", "seed", "sampler", "repair", "evaluation", "motion"}
DEFAULT_BUDGET = {"minutes": 10.0}
IMITATION_ENV_DEFAULTS = {"max_tracking_error_m": 0.3}
"""Imitation jobs end an episode 0.3 m off the clip (the success bound), so samples are spent
near the motion. Measured on 05_06 at equal samples (bench/bench_quality.py, seeds 0 and 1):
49 frames tracked from frame 0 at 200 k samples against 30 and 29 without it (at 300 k: 70
and 51 against 57 and 61, noisy). Saved jobs keep what they trained with."""
NEW_JOB_ENV_DEFAULTS = {"canonical_tilt": True}
"""New jobs, imitation and dual (core.synthesis.job), observe the root's tilt with one sign
(EnvConfig.canonical_tilt; saved jobs without the key were trained without it). Side by side,
5 min, one core each, seed 0: 05_06 tracked 110 frames at 3 min against 74, and 114 at
131 / 66 mm at 5 min against 112 at 149 / 94; 35_17 played whole at 5 min either way
(81 / 38 mm, 46 % against 85 / 30, 47 %)."""
NEW_IMITATION_ENV_DEFAULTS = {"residual_max_lift": 0.2}
"""New imitation jobs cap the residual force's lift at 0.2 of body weight (env.residual_max_lift),
with the torque limits x1.5 (IMITATION_HUMANOID_DEFAULTS): unbounded, a policy leaned on it to
float (35_17's 10-minute policy had no foot on the floor in 62 % of the frames, held up by
+349 N there). Both together against neither, 10 minutes, one core per job, seed 0, world /
root-relative MPJPE and residual force: 35_17 73 / 39 mm, 24.7 % against 49 / 18, 55 %;
05_06 76 / 43, 13.3 % against 76 / 38, 18.1 %; 05_13 54 / 43, 11.8 % against 60 / 49,
12.6 %; 90_05 40 / 24, 14.4 % against 44 / 23, 13.5 %; the Bandai walk 60 / 35, 14.5 %
against 58 / 36, 14.1 % (docs/quality-history.md). The cap alone (the paper's torque limits) left
05_06 at frame 118 at 10 minutes: its leap needs the stronger legs once the force cannot
carry it. Saved jobs keep what they trained with (no cap)."""
IMITATION_PPO_DEFAULTS = {"log_std": -1.6, "policy_lr": 3e-4, "target_kl": 0.02}
"""Imitation jobs with the fast PPO preset.
Exploration noise std 0.2 (0.1 rad of PD target) instead of the paper's 0.1. With the tracking
bound, against both old settings (300 k samples, seed 0): 05_06 tracks 72 frames against 51;
02_01 plays whole at 180 k samples against 300 k; 35_17 tracks 36 frames against 20. It costs
residual force: 28 % of body weight against 13 % on 05_06, 47 % against 23 % on 35_17.
A learning rate that follows the update's KL (target_kl 0.02; up to 3e-4, the preset's fixed
rate is 1e-4; it settles near 1.3e-4). Sessions 18-19, 10 minutes, one core per job, side by
side, 9 pairs (every bench clip on seed 0, 05_06 also on seed 1, 35_17 twice): 9 successes
against 8 (05_06 seed 0 fell at frame 121 on 1e-4), mean world MPJPE 66 against 72 mm, residual
force 16.8 against 18.4 % of body weight, lower on 7 of 9 (docs/quality-history.md: session 19)."""
MOTION_SETTINGS = {"general": {}, "run": {"env": {"residual_max_push": 0.1}, "reward": {"w_foot_vel": 0.2}}}
"""A job's `"motion"`: settings for a kind of motion, under the job's own (which win). A job
folder's config.json spells out what they resolved to, so it does not keep the key. New jobs
default to "auto" (_detected_motion: "run" for a clip that runs, core.motion_kind); a saved
config.json without the key is "general".
"run" (implicit mode only): the residual force's horizontal push cut to 0.1 of body weight
(env.residual_max_push), so the feet move the body, and the feet's velocity term
(reward.w_foot_vel 0.2), so they do it without sliding. Session 25, 10 minutes, one core per
job, two at a time (world / root-relative MPJPE, residual force as % of body weight, skating
with the reference's): 35_17 (a run), seed 2 side by side with the defaults: 62 / 36 mm,
20.2 %, 0.32 (0.34) against 62 / 25, 29.0 %, 0.26; seed 1: 64 / 27, 15.3 %, 0.42 (the defaults
in session 24: 65 / 27, 24.4 %, 0.34; the push cap alone: 66 / 33, 14.8 %, feet sliding at
0.58). Not the default: on seed 0, beside this session's bench of the defaults, every other
clip tracks worse for less force: the walks 02_01 24 / 10, 9.7 % against 23 / 9, 11.9 %, Bandai
70 / 41, 11.5 % against 63 / 35, 12.6 %, the synthetic 59 / 26, 9.7 % against 32 / 18, 14.0 %;
05_06 91 / 47, 11.6 % against 78 / 41, 16.2 %; 05_13 71 / 59, 9.4 % against 52 / 43, 14.2 %;
90_05 63 / 30, 12.1 % against 39 / 22, 14.3 % (docs/quality-history.md: session 25)."""
IMITATION_RESIDUAL_MAX = 0.45
"""New imitation jobs move their residual weight with their evaluations, from the preset's up
to this (reward.w_residual_max, core.jobs.curriculum): up while the clip plays whole on more
than 15 % of body weight in residual force, down otherwise. A/B: docs/quality-history.md.
Not for a job that sets w_residual_max (null: off) or w_residual_end, or evaluates only at
its ends (evaluation.interval_s 0); saved jobs keep what they trained with.
0.7 (session 16, 35_17 where 0.45 is reached, 10 minutes, one core each, side by side, seed 0):
75 / 31 mm at 21.2 % of body weight against 62 / 27 mm at 27.0 %: less force for more error,
neither at the targets; not kept."""
IMITATION_HUMANOID_DEFAULTS = {"timestep_s": 1.0 / 300.0, "floor_timeconst_s": 0.007, "floor_decides_contact": True,
                               "torque_scale": 1.5, "solver": "pgs", "solver_iterations": 20, "level_feet": "auto"}
"""Imitation jobs simulate at 300 Hz (10 steps per 30 Hz action), not the paper's 450 (15):
a third fewer physics steps per sample, so ~1.27x the samples in a minute (bench_quality, one
core per job, side by side, seed 0). At equal minutes it tracked as well or better: 5 min on
05_06, 112 frames at 127 / 73 mm world / root-relative (0.74 M samples) against 113 frames at
153 / 87 mm (0.58 M); 02_01 played whole at 42 / 12 mm, 21 % of body weight in residual force
(0.66 M) against 51 / 12 mm, 23 % (0.57 M); ground penetration 24 and 21 mm against 20 and 18.
240 Hz (8 steps) against 300 side by side: about as good (05_06 113 against 111 frames, 132
against 145 mm; 02_01 40 against 42 mm) but sinks deeper (30 and 25 mm against 22 and 21), so
300 it is. A stiffer floor contact (time constant 0.01 s, MuJoCo's default 0.02), side by side
at 300 Hz for 4 min: feet sink 18 and 16 mm against 22 and 21 (05_06, 02_01), tracking as well
(111 frames both; 02_01 43 / 13 mm against 49 / 13). That 0.01 was in fact 0.015: MuJoCo
mixes a contact's parameters from both geoms, and the body geoms keep 0.02. Now the floor
decides its contacts, at 0.007 s (about two 300 Hz steps, the stiffest MuJoCo allows), side by
side for 5 min, seed 0: feet sink at most 9 mm against 16 (02_01, tracking 37 / 12 mm against
38 / 11) and 9 against 17 (05_06, 113 frames at 138 mm against 112 at 129); the floor deciding
at 0.01: 11 and 15 mm. Saved jobs keep what they trained with (their config spells out the
timestep; a contact setting missing from it means the old one). The torque limits are the
paper's x1.5 (ankles 150 N m, knees 225, hips 300; a 65 kg runner's ankle peaks near 160-195
N m): at x1 the ankles were at their limit in 8-13 % of 35_17's frames and of a synthesized
walk's steps. Alone, x1.5 gave 35_17 65 / 21 mm at 40.5 % against 49 / 18 at 55 %, 05_06
79 / 41, 15.7 % against 76 / 38, 18.1 %, 05_13 59 / 46, 11.9 % against 60 / 49, 12.6 %,
90_05 52 / 30, 13.0 % against 44 / 23, 13.5 %; with the lift cap (NEW_IMITATION_ENV_DEFAULTS)
it lets the legs carry what the cap takes from the residual force.
MuJoCo's PGS constraint solver, not its default Newton (session 23): 1.1-1.3x the samples in
the same minutes (the clip's contacts are few, and PGS steps cheaply through them). 10 pairs
(bench_quality, 10 minutes, one core per job, side by side: every bench clip on seed 1, 05_06,
35_17 and 90_05 also on seed 0), the best policy by each mark, mean over the pairs, PGS
against Newton: at 3 minutes 4 of 10 whole against 3, world / root-relative MPJPE 107 / 58 mm
against 143 / 73; at 5 minutes 8 and 8 whole, 71 / 44 against 82 / 48; at 10 minutes 10 and 10
whole, 54 / 29 against 56 / 33 (world better on 6 of 10 pairs, root-relative on 7, 2 equal), residual force 16.3 % of body weight
against 16.1 % (lower on 5 of 10; 05_06 seed 0 +4.1 points, 02_01 +1.9), penetration and
skating the same (docs/quality-history.md: session 23).
At most 20 PGS iterations a step, not MuJoCo's 100 (session 29): 1.10x the samples in 10
minutes (05_06, one core per job, side by side, seed 0: 1.19 M against 1.08 M) at the same
quality (whole, 73 / 37 mm on 15.4 % of body weight against 74 / 38 mm on 15.9 %; feet 3 mm
into the floor against 4); 05_13 1.05x (beside other work), whole at 64 / 51 mm on 9.7 % against
69 / 59 on 12.8 %. Saved jobs keep 100 (a config.json without the key).
A foot whose roll wanders where it stands is levelled (level_feet "auto", session 30; of the
bench's clips only 05_06's right foot). 05_06, 10 minutes, one core per job, side by side:
seed 1, 69 / 35 mm on 20.5 % of body weight, skating 0.22 m/s (the levelled reference's own
0.31) against 82 / 45 mm on 16.9 %, skating 0.38 (0.20); seed 0, both feet levelled
(level_feet true) 70 / 38 mm on 16.2 %, skating 0.21 (0.31) against 79 / 41 on 14.6 %, 0.33
(0.20), and "auto" beside true 68 / 34 on 18.0 %, 0.25 against 74 / 44 on 18.0 %, 0.20: less
error and the skating target met, for 2-4 points more residual force. Saved jobs keep the
file's roll (a config.json without the key)."""
IMITATION_EVALUATION_DEFAULTS = {"physics_refine": 2}
"""New imitation jobs play their evaluations, and so Bake, at 600 Hz on a floor of 0.0035 s:
twice the training's rate, and the floor as hard as that rate allows (two steps, as the
training's 0.007 s is two of its). At 300 Hz a foot landing from a jump at 1.8 m/s is first
found 5 mm into the floor and takes four steps to stop: the feet sank up to 21 mm (90_05's
landing; the 95th percentile of the frames was 3 mm). The 34 best and last policies of
session 12's 10-minute jobs (05_06, 05_13, 90_05, 35_17, the 3-minute demo) replayed both
ways (bench/bench_physics_refine.py): every one of the 32 successes stays a success; peak penetration 5-21 mm -> 1-8 mm;
world MPJPE -2.5 to +10.9 mm (median +1.5); foot skating -0.12 to +0.04 m/s. Training
stays at 300 Hz (its samples cost half); an evaluation costs twice a 300 Hz one (about
0.1 s more for 05_06). Saved jobs keep playing as they trained."""
MIN_FRAMES = 10
"""Shortest clip (at 30 Hz) worth training on: a third of a second."""


@dataclasses.dataclass
class EvaluationConfig:
    """The evaluations a training job makes of itself (evals.jsonl, best.pt: core.jobs.evals)."""

    interval_s: float = 30.0
    """Seconds of training between two plays of the whole clip (0: only after the first and
    the last iteration). One play of a 30 s clip costs about a second on one core."""

    def __post_init__(self):
        if not self.interval_s >= 0:
            raise ConfigError(f"evaluation.interval_s must be >= 0 seconds, got {self.interval_s!r}")


@dataclasses.dataclass
class ImitationEvaluationConfig(EvaluationConfig):
    """An imitation job's evaluations, which are also what `evaluate` and Bake play."""

    physics_refine: int = 1
    """Each physics step of the training is played as this many finer ones, the floor
    contact's time constant shortened as much (core.evaluate.refined_humanoid): the same
    policy at 30 Hz in a finer simulation with a harder floor. 1: as trained. New imitation
    jobs get IMITATION_EVALUATION_DEFAULTS."""


class JobMethods:
    """What every training job config does: JSON out, and what a resume may not change."""

    def to_dict(self):
        """The resolved config as plain JSON (every setting spelled out)."""
        return to_dict(self)

    def identity(self):
        return resume_identity(self)


@dataclasses.dataclass
class Job(JobMethods):
    """A fully resolved job config."""

    clip: str
    asf: str
    up_axis: str
    units: object
    fps: object
    humanoid: HumanoidConfig
    env: EnvConfig
    reward_preset: str
    reward: object
    ppo_preset: str
    ppo: object
    budget: Budget
    seed: int
    sampler: SamplerConfig = dataclasses.field(default_factory=SamplerConfig)
    repair: RepairConfig = dataclasses.field(default_factory=RepairConfig)
    evaluation: ImitationEvaluationConfig = dataclasses.field(default_factory=ImitationEvaluationConfig)


def resume_identity(job):
    """What may not change across a resume of a job: everything but the budget, the PPO
    settings (checked by the trainer itself), the thread count and where the sampling runs
    (backend, cluster address: a job may move between a workstation and a cluster)."""
    d = to_dict(job)
    d.pop("budget")
    d.pop("ppo")
    d.pop("evaluation", None)
    d["env"].pop("num_threads", None)
    for key in RESUME_FREE:
        d.get("sampler", {}).pop(key, None)
    return d


def resolve(raw, base_dir=None, saved=False):
    """Job from a config dict; relative clip/asf paths are taken from `base_dir`. Raises ConfigError.
    saved: it is a job folder's config.json, whose missing humanoid settings mean what they
    meant when it was written (the HumanoidConfig defaults), not IMITATION_HUMANOID_DEFAULTS."""
    if not isinstance(raw, dict):
        raise ConfigError("the job config must be a JSON object")
    unknown = sorted(set(raw) - TOP_KEYS)
    if unknown:
        raise ConfigError(f"unknown setting(s) {', '.join(map(repr, unknown))}; known: {', '.join(sorted(TOP_KEYS))}")
    if not raw.get("clip"):
        raise ConfigError("the job config needs 'clip': a .bvh, .amc or exported .npz motion")

    def path(p):
        if p is None:
            return None
        return os.path.abspath(os.path.join(base_dir or ".", p))

    seed = raw.get("seed", 0)
    if not isinstance(seed, int):
        raise ConfigError(f"seed must be an integer, got {seed!r}")
    reward = raw.get("reward") or {}
    ppo = raw.get("ppo") or {}
    if not isinstance(reward, dict) or not isinstance(ppo, dict):
        raise ConfigError("'reward' and 'ppo' must be objects of settings")
    ppo = {**(IMITATION_PPO_DEFAULTS if raw.get("ppo_preset", "fast") == "fast" else {}), **ppo}
    ppo.setdefault("seed", seed)
    env = raw.get("env") or {}
    if not isinstance(env, dict):
        raise ConfigError("'env' must be an object of settings")
    motion = raw.get("motion", "general" if saved else "auto")
    if motion == "auto":
        motion = _detected_motion(raw, path, env)
    env, reward = _with_motion(motion, env, reward)
    new_env = {} if saved else {**NEW_JOB_ENV_DEFAULTS, **(NEW_IMITATION_ENV_DEFAULTS if _implicit(env) else {})}
    env = from_dict(EnvConfig, {**IMITATION_ENV_DEFAULTS, **new_env, **env}, "env")
    evaluation = from_dict(ImitationEvaluationConfig, {**({} if saved else IMITATION_EVALUATION_DEFAULTS),
                                                       **(raw.get("evaluation") or {})}, "evaluation")
    job = Job(clip=path(raw["clip"]), asf=path(raw.get("asf")), up_axis=raw.get("up_axis", "auto"),
              units=raw.get("units", "auto"), fps=raw.get("fps"),
              humanoid=from_dict(HumanoidConfig, {**({} if saved else IMITATION_HUMANOID_DEFAULTS),
                                                  **(raw.get("humanoid") or {})}, "humanoid"),
              env=env,
              reward_preset=raw.get("reward_preset", "ballet"),
              reward=_with_residual_curriculum(reward_config(raw.get("reward_preset", "ballet"), **reward), reward,
                                               evaluation, saved),
              ppo_preset=raw.get("ppo_preset", "fast"), ppo=ppo_config(raw.get("ppo_preset", "fast"), **ppo),
              budget=from_dict(Budget, raw.get("budget") or DEFAULT_BUDGET, "budget"), seed=seed,
              sampler=sampler_from_config(raw.get("sampler"), env, saved),
              repair=from_dict(RepairConfig, raw.get("repair") or {}, "repair"),
              evaluation=evaluation)
    check_has_evaluations(job.reward, job.evaluation)
    return job


def _with_motion(motion, env, reward):
    """(env, reward) settings dicts with MOTION_SETTINGS[motion] under them."""
    if not isinstance(motion, str) or motion not in MOTION_SETTINGS:
        raise ConfigError(f"motion: unknown kind of motion {motion!r}; choose one of auto, {', '.join(MOTION_SETTINGS)}")
    extra = MOTION_SETTINGS[motion]
    if extra and not _implicit(env):
        raise ConfigError(f"motion {motion!r} caps the implicit residual force: it needs env.residual_mode "
                          f"'implicit', not {env.get('residual_mode')!r}")
    return {**extra.get("env", {}), **env}, {**extra.get("reward", {}), **reward}


def _detected_motion(raw, path, env):
    """A new job's `"motion": "auto"` (the default): "run" for an implicit job on a clip that
    runs (core.motion_kind), else "general". A clip that cannot be read here is "general":
    build_problem reports what is wrong with it."""
    from .errors import MocapFormatError
    from .mocap import load
    from .motion_kind import motion_kind

    if not _implicit(env):
        return "general"
    try:
        clip = load(path(raw["clip"]), asf=path(raw.get("asf")), up_axis=raw.get("up_axis", "auto"),
                    units=raw.get("units", "auto"), fps=raw.get("fps"))
    except (OSError, MocapFormatError):
        return "general"
    return motion_kind(clip)


def _implicit(env):
    """Whether a job's own env settings (a dict) leave it the implicit residual force (the
    default), which the lift cap applies to."""
    return env.get("residual_mode", EnvConfig.residual_mode) == "implicit"


def _with_residual_curriculum(reward, raw_reward, evaluation, saved):
    """RewardConfig `reward` with IMITATION_RESIDUAL_MAX for a new job that leaves it to us
    (raw_reward: the job's own reward settings; evaluation: its EvaluationConfig)."""
    if saved or {"w_residual_max", "w_residual_end"} & set(raw_reward) or not evaluation.interval_s > 0:
        return reward
    return dataclasses.replace(reward, w_residual_max=max(IMITATION_RESIDUAL_MAX, reward.w_residual))


def read_config_file(path):
    """Job from a job folder's saved config.json (paths relative to the file; resolve's saved)."""
    try:
        with open(path) as f:
            raw = json.load(f)
    except OSError as e:
        raise ConfigError(f"{path}: cannot read ({e.strerror})") from None
    except json.JSONDecodeError as e:
        raise ConfigError(f"{path}, line {e.lineno}: not valid JSON ({e.msg})") from None
    return resolve(raw, os.path.dirname(os.path.abspath(path)), saved=True)


def build_problem(job):
    """(clip, humanoid, reference) of a job; bad files raise MocapFormatError, short clips ConfigError."""
    return build_problem_with_repairs(job)[:3]


def build_problem_with_repairs(job):
    """(clip, humanoid, reference, [Repair]): the clip's glitches are repaired first (job.repair)."""
    from .humanoid import build
    from .mocap import load
    from .mocap.repair import repair_glitches
    from .reference import make_reference

    clip = load(job.clip, asf=job.asf, up_axis=job.up_axis, units=job.units, fps=job.fps)
    clip, repairs = repair_glitches(clip, job.repair)
    hum = build(clip, dataclasses.replace(job.humanoid))
    if clip.duration_s * job.env.policy_fps < MIN_FRAMES:
        raise ConfigError(f"{job.clip}: {clip.duration_s:.2f} s is too short to train on "
                          f"(needs at least {MIN_FRAMES / job.env.policy_fps:.2f} s)")
    ref = make_reference(clip, hum, job.env.policy_fps)
    return clip, hum, ref, repairs


def env_shards(job, humanoid, reference):
    """The job's training envs as an EnvShards recipe (what the sampler splits into workers)."""
    return EnvShards(functools.partial(make_env, job, humanoid, reference), num_envs=job.env.num_envs,
                     seed=job.seed, threaded=True, num_threads=job.env.num_threads)


def job_evaluator(job, humanoid, reference):
    """policy -> metrics of one play of the whole clip (core.evaluate.evaluate_policy)."""
    from .evaluate import evaluate_policy

    def evaluate(policy):
        return evaluate_policy(job, humanoid, reference, policy, job.clip)[1]

    return evaluate


def make_env(job, humanoid, reference, num_envs=None, seed=None, **env_overrides):
    """The job's ImitationEnv (optionally with other env settings, e.g. one env to evaluate)."""
    from .envs.imitation import ImitationEnv

    cfg = dataclasses.replace(job.env, **({"num_envs": num_envs} if num_envs else {}), **env_overrides)
    return ImitationEnv(humanoid, reference, cfg, job.reward, seed=job.seed if seed is None else seed)
