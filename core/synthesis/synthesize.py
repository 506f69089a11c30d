"""Never-ending motion: the kinematic and the control policy played together for any length.

    run = synthesize(job_dir, seconds=600, seed=3)
    synth = load_synthesizer(job_dir)            # load once, play many seeds (crowds)
    runs = [synthesize(synth, 60, seed) for seed in (1, 2, 3)]
writes nothing itself; `save_result` writes the evaluate layout (qpos, body_pos, body_quat,
residual_force, residual_point, foot_contact, ref_body_pos, body_names, fps), so the same
bake code applies. A fall is counted and the character restarts from a fresh stretch of
the data, moved to where it fell and turned to its heading, so the result always has the
length asked for. `falls` counts every restart; of
them, `flights` left the data's root heights upwards (residual forces lifting the body off,
core.synthesis.dual_env) and `blowups` were simulations MuJoCo found unstable;
`restart_frames` says where each restart happened. `run_guards` counts the runs that were
about to fall and slowed to a walk instead (core.synthesis.run_guard).

Actions are drawn from the control policy's Gaussian (its fixed std, seeded by `seed`), as
in training, not its mean (a Bandai policy: 0 falls in 120 s sampled against 3 with the mean
action). `mean_action=True` plays the mean. Within a process a seed repeats exactly; runs of
one seed in separate processes can part by ~1e-15 just after a restart (not found why), which
the chaotic dynamics may then grow.
"""
import dataclasses
import time

import numpy as np

from ..evaluate import Recorder, policy_action


@dataclasses.dataclass
class Synthesizer:
    """A trained dual-policy model, ready to play: its job, what the job builds (humanoid,
    clips, forecaster) and the control policy. Picklable, so a crowd on Ray ships it to the
    workers once (core.synthesis.ray_crowd) instead of every node reading the job folder."""

    job: object
    problem: object
    policy: object
    steering: object = None
    """core.synthesis.steering.SpeedSteering (which of several forecasts to play), or None:
    the CVAE's single draw per segment."""


def load_synthesizer(job_dir, candidates=None, speed_m_s=None, max_tempo=None, run_guard_m=None, straighten=None):
    """The Synthesizer of a train-dual job folder (config.json, its kinematic job, and the
    best policy it evaluated while training, best.pt, else its last, policy.pt), steered
    toward `speed_m_s` (None: the training clips' median speed) by choosing among
    `candidates` forecasts per segment (None: steering.DEFAULT_CANDIDATES) and playing the
    chosen one up to `max_tempo` times as fast (None: steering.DEFAULT_MAX_TEMPO), a runner
    about to fall slowing to a walk `run_guard_m` above the fall line (None:
    steering.DEFAULT_RUN_GUARD_M; 0: off), each forecast turned against the character's drift
    with gain `straighten` (None: steering.DEFAULT_STRAIGHTEN; 0: off); candidates 1 and
    max_tempo 1: no steering, the paper's single draw (and no run guard, no straightening)."""
    from ..jobs import load_policy, policy_file
    from .job import build_dual, load_dual_job

    job = load_dual_job(job_dir)
    problem = build_dual(job)
    return Synthesizer(job, problem, load_policy(policy_file(job_dir)[0]),
                       steering_for(problem, candidates, speed_m_s, max_tempo, run_guard_m, straighten))


def steering_for(problem, candidates=None, speed_m_s=None, max_tempo=None, run_guard_m=None, straighten=None):
    """The SpeedSteering of load_synthesizer's arguments (None for one draw played as drawn)."""
    from .steering import (DEFAULT_CANDIDATES, DEFAULT_MAX_TEMPO, DEFAULT_RUN_GUARD_M, DEFAULT_STRAIGHTEN,
                           SpeedSteering, data_speed)

    candidates = DEFAULT_CANDIDATES if candidates is None else candidates
    max_tempo = DEFAULT_MAX_TEMPO if max_tempo is None else max_tempo
    if candidates == 1 and max_tempo == 1:
        return None
    speed = data_speed(problem) if speed_m_s is None else float(speed_m_s)
    guard = DEFAULT_RUN_GUARD_M if run_guard_m is None else float(run_guard_m)
    gain = DEFAULT_STRAIGHTEN if straighten is None else float(straighten)
    return SpeedSteering(speed, candidates, float(max_tempo), guard, gain)


ACTION_SEED_OFFSET = 104_729
"""The action noise's stream: seed + this (apart from the env's and the forecasts' streams)."""


def synthesize(synthesizer, seconds, seed=0, progress=None, mean_action=False):
    """Play for `seconds` (simulated) from a Synthesizer or a job folder; returns dict of
    arrays plus falls, wall_s, speed. Actions are sampled from the policy (see the module
    docstring) unless mean_action."""
    from .job import make_dual_env

    if not isinstance(synthesizer, Synthesizer):
        synthesizer = load_synthesizer(synthesizer)
    job, problem, policy = synthesizer.job, synthesizer.problem, synthesizer.policy
    env = make_dual_env(job, problem, num_envs=1, segments=0, seed=seed, num_threads=1, init_noise=0.0)
    policy.check_fits(env, "the synthesizer's control policy")
    env.auto_reset = False
    env.rewarded = False
    env.steering = synthesizer.steering
    obs = env.reset(seed=seed)[0]
    rec = Recorder(env)
    rec.record()
    ref_pos = [env.seg["qpos"][0, 0, :3].copy()]
    steps = int(round(seconds * env.config.policy_fps))
    std = np.exp(np.asarray(policy.meta["log_std"], dtype=np.float64))
    noise = np.random.default_rng(int(seed) + ACTION_SEED_OFFSET)
    ends, t0 = [], time.perf_counter()  # (frame, how) of each episode end
    for k in range(steps):
        action = policy_action(policy, obs)
        if not mean_action:
            action = action + std * noise.standard_normal(action.shape)
        obs, _, done, info = env.step(action)
        obs = obs[0]
        rec.record(info["residual_vectors"][0], info["residual_points"][0])
        ref_pos.append(env._ref_now()["qpos"][0, :3].copy())
        if done[0]:
            ends.append((k + 1, "blowup" if info["unstable"][0] else "flight" if info["flew"][0] else "fall"))
            env.restart_in_place(0)
            obs = env._observe(env._gather())[0]
        if progress and k % 300 == 0:
            progress(k, steps)
    wall = time.perf_counter() - t0
    out = rec.arrays()
    kinds = [how for _, how in ends]
    out.update(falls=len(ends), flights=kinds.count("flight"), blowups=kinds.count("blowup"), run_guards=env.guards,
               restart_frames=np.array([f for f, _ in ends], dtype=np.int64), wall_s=wall, realtime_factor=seconds / wall if wall > 0 else float("inf"),
               body_names=[p.name for p in env.humanoid.plan], fps=env.config.policy_fps,
               residual_mode=env.config.residual_mode, root_ref=np.array(ref_pos))
    return out


def save_result(run, path):
    """Write a synthesis run as .npz in evaluate's layout (atomically)."""
    from ..jobs.files import atomic_write

    arrays = {k: v for k, v in run.items()
              if k not in ("penetration", "falls", "flights", "blowups", "run_guards", "wall_s", "realtime_factor")}
    arrays["body_names"] = np.array(run["body_names"])
    arrays["fps"] = np.array(run["fps"])
    arrays["residual_mode"] = np.array(run["residual_mode"])
    arrays["falls"] = np.array(run["falls"])
    atomic_write(path, lambda f: np.savez(f, **arrays))
