"""Play a trained policy deterministically over the whole clip and measure it.

    result, metrics = evaluate_job("jobs/ballet")
result.npz (per 30 Hz frame): qpos (F, nq), body_pos (F, B, 3), body_quat (F, B, 4),
ref_body_pos (F, B, 3), residual_force (F, M, 3) world N, residual_point (F, M, 3) world m,
foot_contact (F, 2) bool, foot_height (F, 2) m, body_names, fps. metrics.json: the metric names of DESIGN.md.
"""
import copy
import dataclasses
import os

import mujoco
import numpy as np

GRAVITY = 9.81
CONTACT_HEIGHT_M = 0.02
SUCCESS_MAX_ERROR_M = 0.3
"""Success (issue 13): the clip played to its end without a fall, and no frame's mean joint
position error above this (a policy that stays up but wanders off the motion is no success)."""


class Recorder:
    """Per-frame record of env `i`: qpos, body poses, residual forces, foot contacts, penetration."""

    FIELDS = ("qpos", "body_pos", "body_quat", "residual_force", "residual_point", "foot_contact", "foot_height",
              "penetration")

    def __init__(self, env, i=0):
        self.env, self.data = env, env.datas[i]
        plan = env.humanoid.plan
        self.foot_index = [k for k, p in enumerate(plan) if p.role == "foot"]
        self.feet = [int(env.humanoid.body_ids[k]) for k in self.foot_index]
        self.foot_geoms = foot_geoms(env.model, self.feet)
        self.floor = env.model.geom("floor").id
        self.rows = {k: [] for k in self.FIELDS}
        self.slots = len(env.residual.body_ids) if env.config.residual_mode == "explicit" else int(env.residual.dim > 0)

    def record(self, force=None, point=None):
        """Append the current state; force/point (M, 3) world (zeros when None)."""
        env, data, rows = self.env, self.data, self.rows
        zero = np.zeros((self.slots, 3))
        rows["qpos"].append(data.qpos.copy())
        rows["body_pos"].append(data.xpos[env.humanoid.body_ids].copy())
        rows["body_quat"].append(data.xquat[env.humanoid.body_ids].copy())
        rows["residual_force"].append(zero if force is None else force)
        rows["residual_point"].append(zero if point is None else point)
        self._record_contacts()

    def _record_contacts(self):
        env, data, rows = self.env, self.data, self.rows
        mujoco.mj_collision(env.model, data)
        touching, depth = set(), 0.0
        for c in data.contact[:data.ncon]:
            if self.floor in (c.geom1, c.geom2):
                other = c.geom2 if c.geom1 == self.floor else c.geom1
                touching.add(int(env.model.geom_bodyid[other]))
                depth = max(depth, -float(c.dist))
        rows["foot_contact"].append([f in touching for f in self.feet])
        rows["foot_height"].append(foot_heights(env.model, data, self.foot_geoms))
        rows["penetration"].append(depth)

    def arrays(self):
        out = {k: np.array(v) for k, v in self.rows.items()}
        out["foot_index"] = np.array(self.foot_index, dtype=int)
        return out


def foot_geoms(model, feet):
    """Per foot body id, its geom ids (what foot_heights reads)."""
    return [np.flatnonzero(model.geom_bodyid == f) for f in feet]


def box_foot_geoms(model, feet):
    """foot_geoms of the foot body ids `feet` when each foot's first geom is a box (what
    corner_slip measures), else None."""
    geoms = foot_geoms(model, feet)
    return geoms if all(len(g) and model.geom_type[g[0]] == mujoco.mjtGeom.mjGEOM_BOX for g in geoms) else None


def foot_heights(model, data, geoms):
    """Lowest world z (m) of each foot's collision shapes (`geoms`: foot_geoms), after
    kinematics: the gait figures' stance (core.synthesis.gait), the same for simulation and mocap."""
    from .reference import lowest_geom_z

    return [lowest_geom_z(model, data, g) for g in geoms]


def policy_action(policy, obs):
    """The policy's mean action for one env's observation, as a (1, act_dim) float64 array."""
    return np.asarray(policy(obs[None] if obs.ndim == 1 else obs), dtype=np.float64).reshape(1, -1)


def play(env, policy, start=0):
    """Run env 0 from reference frame `start` with the mean action until a fall or the clip's end
    (no reward computed: env.rewarded)."""
    env.auto_reset = False
    env.rewarded = False
    env.reset(seed=0)
    env.reset_at(0, start, noise=False)
    obs = env._observe(env._gather())
    rec = Recorder(env)
    rec.record()
    fall = None
    while True:
        obs, _, done, info = env.step(policy_action(policy, obs))
        rec.record(info["residual_vectors"][0], info["residual_points"][0])
        if info["fell"][0] or info["unstable"][0]:
            fall = int(env.t[0])
        if done[0]:
            break
    out = rec.arrays()
    out["fall_frame"] = fall
    return out


def residual_magnitudes(run):
    """(F,) residual force per frame of a record, N: the sum of its forces' magnitudes."""
    return np.linalg.norm(run["residual_force"], axis=2).sum(axis=1)


def play_reference(env, reference, start=0, frames=None):
    """The reference itself through a Recorder (kinematics only, env 0's data): its foot
    contacts, skating and penetration by the same measure as a simulated run's."""
    data = env.datas[0]
    rec = Recorder(env)
    stop = reference.frames if frames is None else min(reference.frames, start + frames)
    for t in range(start, stop):
        data.qpos[:] = reference.qpos[t]
        mujoco.mj_kinematics(env.model, data)
        rec.rows["body_pos"].append(data.xpos[env.humanoid.body_ids].copy())
        rec._record_contacts()
    return {"foot_contact": np.array(rec.rows["foot_contact"]), "body_pos": np.array(rec.rows["body_pos"]),
            "foot_height": np.array(rec.rows["foot_height"]), "penetration": np.array(rec.rows["penetration"]),
            "foot_index": np.array(rec.foot_index, dtype=int)}


def frame_errors(body_pos, ref_body_pos):
    """(F,) mean over bodies of the world position error, m; body_pos, ref_body_pos (F, B, 3)."""
    return np.linalg.norm(body_pos - ref_body_pos, axis=2).mean(axis=1)


def root_relative_mpjpe_mm(body_pos, ref_body_pos):
    """MPJPE after moving each frame's root (body 0) onto the reference's, mm: how well the
    pose is tracked, whatever the drift on the floor. body_pos, ref_body_pos (F, B, 3)."""
    rel = (body_pos - body_pos[:, :1]) - (ref_body_pos - ref_body_pos[:, :1])
    return float(np.linalg.norm(rel, axis=2).mean() * 1000)


def metrics_of(run, reference, mass_kg, start=0, reference_run=None):
    """The metrics of DESIGN.md from a play() record; reference_run: play_reference() of the
    same frames, for the reference's own foot skating and penetration."""
    f = run["body_pos"].shape[0]
    ref = reference.body_pos[start:start + f]
    errors = frame_errors(run["body_pos"], ref)
    mpjpe = float(errors.mean() * 1000)
    mags = residual_magnitudes(run)[1:] if run["residual_force"].size else np.zeros(1)
    skate = foot_skating(run, reference.fps)
    whole = start + f >= reference.frames
    off = np.flatnonzero(errors > SUCCESS_MAX_ERROR_M)
    off_frame = start + int(off[0]) if off.size else None
    success = run["fall_frame"] is None and whole and off_frame is None
    ends = [e for e in (run["fall_frame"], off_frame) if e is not None]
    extra = {}
    if reference_run is not None:
        extra = {"ref_foot_skating_m_s": round(foot_skating(reference_run, reference.fps), 4),
                 "ref_ground_penetration_mm": round(float(reference_run["penetration"].max() * 1000), 2)}
    return {
        "mpjpe_mm": round(mpjpe, 2),
        "mpjpe_root_mm": round(root_relative_mpjpe_mm(run["body_pos"], ref), 2),
        "max_frame_error_mm": round(float(errors.max() * 1000), 2),
        "success": success,
        "fall_frame": run["fall_frame"],
        "off_track_frame": off_frame,
        "frames": int(f),
        "frames_tracked": int(min(ends) - start if ends else f),
        "residual_force_mean_n": round(float(mags.mean()), 3),
        "residual_force_peak_n": round(float(mags.max()), 3),
        "residual_force_body_weight_ratio": round(float(mags.mean() / (mass_kg * GRAVITY)), 5),
        "foot_skating_m_s": round(skate, 4),
        "ground_penetration_mm": round(float(run["penetration"].max() * 1000), 2),
        **extra,
    }


def pair_speeds(body_pos, fps):
    """(F - 1, B) horizontal speed of each body from frame k to k + 1, m/s; body_pos (F, B, 3) m."""
    return np.linalg.norm(np.diff(body_pos[:, :, :2], axis=0), axis=2) * fps


def foot_skating(run, fps, pairs=None):
    """Mean horizontal speed (m/s) of a foot between two frames in which it touches the floor;
    pairs: optional (F - 1,) bool, the frame pairs (k, k + 1) to count."""
    feet = run["foot_contact"]
    speeds = []
    for k, b in enumerate(run["foot_index"]):
        both = feet[1:, k] & feet[:-1, k]
        if pairs is not None:
            both = both & pairs
        v = pair_speeds(run["body_pos"][:, [b]], fps)[:, 0]
        speeds.extend(v[both].tolist())
    return float(np.mean(speeds)) if speeds else 0.0


BOX_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)


def corner_slip(model, qpos, geoms, fps):
    """(F - 1, feet) horizontal speed, m/s, of each foot's lowest box corner from frame k to
    k + 1 (the same corner of the box at both): what slides where the foot touches, not the
    ankle's swing about a planted edge (a pirouette on the ball of the foot, a heel-to-toe
    roll), which foot_skating counts. qpos (F, nq); geoms: per foot, its geom ids, the first
    a box (the humanoid's foot: core.humanoid.builder)."""
    data = mujoco.MjData(model)
    boxes = [int(ids[0]) for ids in geoms]
    local = BOX_CORNERS[None] * model.geom_size[boxes][:, None]  # (feet, 8, 3)
    corners = np.empty((len(qpos), len(boxes), 8, 3))
    for t, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        rot = data.geom_xmat[boxes].reshape(-1, 3, 3)
        corners[t] = data.geom_xpos[boxes][:, None] + np.einsum("fij,fcj->fci", rot, local)
    lowest = corners[:-1, :, :, 2].argmin(axis=2)[:, :, None, None]  # the corner on the floor at frame k
    step = (np.take_along_axis(corners[1:], lowest, axis=2) - np.take_along_axis(corners[:-1], lowest, axis=2))[:, :, 0]
    return np.linalg.norm(step[:, :, :2], axis=2) * fps


def foot_slip(model, qpos, geoms, foot_contact, fps, pairs=None):
    """Mean corner_slip (m/s) over the frame pairs in which a foot touches the floor at both
    frames; foot_contact (F, feet) bool; pairs: optional (F - 1,) bool, the frame pairs to
    count. 0 when no foot is down twice in a row."""
    down = np.asarray(foot_contact, dtype=bool)
    both = down[1:] & down[:-1]
    if pairs is not None:
        both = both & np.asarray(pairs, dtype=bool)[:, None]
    return float(corner_slip(model, qpos, geoms, fps)[both].mean()) if both.any() else 0.0


def evaluate_policy(job, humanoid, reference, policy, where="the policy"):
    """Play `policy` (obs -> mean action) over the whole clip from frame 0 without start
    noise, in the job's evaluation physics (evaluation.physics_refine); -> (play() record,
    metrics dict). Any episode cut of the job's training (env.max_episode_frames,
    tracking-error ends) is off: the user's clip is played whole."""
    from .training import make_env

    played = refined_humanoid(humanoid, job.evaluation.physics_refine)
    env = make_env(job, played, reference, num_envs=1, num_threads=1, **EVALUATION_ENV)
    policy.check_fits(env, where)
    run = play(env, policy)
    frames = run["body_pos"].shape[0]
    reference_run = play_reference(env, reference, frames=frames)
    metrics = metrics_of(run, reference, humanoid.mass_kg, reference_run=reference_run)
    geoms = box_foot_geoms(env.model, [int(humanoid.body_ids[k]) for k in run["foot_index"]])
    if geoms is not None:
        metrics["foot_slip_m_s"] = round(foot_slip(env.model, run["qpos"], geoms, run["foot_contact"], reference.fps), 4)
        metrics["ref_foot_slip_m_s"] = round(foot_slip(env.model, reference.qpos[:frames], geoms,
                                                       reference_run["foot_contact"], reference.fps), 4)
    return run, metrics


def refined_humanoid(humanoid, refine):
    """`humanoid` simulated `refine` times finer: its MuJoCo model (a copy) with the timestep
    divided by `refine` and every geom's contact time constant (solref[0], s, when positive)
    as well, so a floor of two training steps stays one of two steps. The policy still acts
    at its own rate (the env substeps `refine` times as often). refine 1: `humanoid` itself."""
    if refine == 1:
        return humanoid
    model = copy.deepcopy(humanoid.model)
    model.opt.timestep /= refine
    timeconst = model.geom_solref[:, 0]
    model.geom_solref[:, 0] = np.where(timeconst > 0, timeconst / refine, timeconst)
    return dataclasses.replace(humanoid, model=model)


EVALUATION_ENV = {"init_noise": 0.0, "max_episode_frames": 0, "max_tracking_error_m": 0.0, "feedback_base_hz": 0.0}
"""Env settings of an evaluation, whatever the job trained with."""


def evaluate_job(job_dir, which="auto"):
    """Evaluate the policy of a job directory; writes result.npz and metrics.json there.
    which: 'best' (best.pt, the best evaluated while training), 'last' (policy.pt), or
    'auto' (best when there is one: a job is usable while it still trains)."""
    from .jobs import policy_file
    from .jobs.checkpoint import load_policy
    from .jobs.files import atomic_write, write_json
    from .training import build_problem, read_config_file

    job = read_config_file(os.path.join(job_dir, "config.json"))
    clip, hum, ref = build_problem(job)
    path, chosen = policy_file(job_dir, which)
    policy = load_policy(path)
    run, metrics = evaluate_policy(job, hum, ref, policy, str(path))
    meta = policy.meta  # the file's meta (iteration, samples): no second load
    metrics.update(policy=chosen, policy_iteration=meta.get("iteration"), policy_samples=meta.get("samples"))
    arrays = {k: v for k, v in run.items() if k not in ("fall_frame", "penetration")}
    arrays.update(ref_body_pos=ref.body_pos[:run["body_pos"].shape[0]], body_names=np.array(ref.body_names),
                  fps=np.array(ref.fps), residual_mode=np.array(job.env.residual_mode))
    atomic_write(os.path.join(job_dir, "result.npz"), lambda f: np.savez(f, **arrays))
    write_json(os.path.join(job_dir, "metrics.json"), metrics)
    return run, metrics
