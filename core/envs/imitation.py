"""Motion imitation (Sec. 3) with residual forces (Sec. 4), N humanoids stepped together.

Observation (per env, heading-invariant): root height (1), root orientation without its
yaw (4), hinge angles (H), root linear velocity in the heading frame (3), root angular
velocity in the root frame (3), hinge velocities (H), phase in the clip (1); then, with
`observe_target`, the reference frame the policy steps to: its hinge angles relative to the
current ones (H), its root height (1), its root position relative to the humanoid's in the
heading frame (3, m) and its heading relative to the humanoid's (sin, cos: 2). Without the
target the state says nothing about where the reference is, so drift cannot be corrected.
Action: H PD-target values (target = base + action_scale * a) then the residual-force
values of the mode (0, 6 or 6 M). PD runs inside MuJoCo (position actuators,
implicitfast); one mj_step(model, data, nstep=substeps) per action at 30 Hz (10 at the
imitation jobs' 300 Hz, 15 at the paper's 450: core.training.IMITATION_HUMANOID_DEFAULTS).
"""
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from ..reference import lowest_geom_z
from ..rotations import quat_conj, quat_mul
from . import rewards as R
from .config import EnvConfig, RewardConfig
from .feedback import root_feedback
from .foot_height import FootBoxes, quat_z_row
from .frames import heading_difference, heading_quat, inverse_rotate, rotate
from .residual import ResidualForces

DEFAULT_EXPLICIT_ROLES = ("pelvis", "foot")
FAILURE_MEMORY = 500
"""Failures an adaptive start remembers (each new one fades the others by 1/500)."""
BADQACC = mujoco.mjtWarning.mjWARN_BADQACC


def tracking_obs(qpos, target, head):
    """A target frame seen from the humanoid: its hinge angles relative to the humanoid's (H),
    its root height (1) and its root position relative to the humanoid's in the heading frame
    (3, m). qpos, target: (N, nq); head: (N, 4) the humanoid's heading -> (N, H + 4)."""
    offset = inverse_rotate(head, target[:, :3] - qpos[:, :3])
    return np.concatenate([target[:, 7:] - qpos[:, 7:], target[:, 2:3], offset], axis=1)


def tracking_arrays(ref, parents, heading_axis=None, feet=None, foot_boxes=None):
    """The per-frame arrays the imitation reward reads, from a Reference (a clip's, or a
    forecast segment's): dict of (T, ...); heading_axis as in core.envs.frames.heading_quat;
    feet: plan indices (F,) whose horizontal velocities the reward reads ("feet_vel_xy",
    (T, F, 2) m/s), or None when its foot-velocity term is off; foot_boxes: (plan indices
    (F,), FootBoxes) whose heights above the reference's own floor it reads ("feet_z", (T, F)
    m: reference_feet_heights), or None."""
    head = heading_quat(ref.qpos[:, 3:7], heading_axis)
    arrays = {"qpos": ref.qpos, "qvel": ref.qvel, "local": R.local_quats(ref.body_quat, parents),
              "ee_rel": inverse_rotate(head[:, None], ref.ee_pos - ref.qpos[:, None, :3]),
              "lin_vel": inverse_rotate(head, ref.qvel[:, 0:3]), "ang_vel": ref.qvel[:, 3:6], "com": ref.com,
              "body_pos": ref.body_pos}
    if feet is not None:
        arrays["feet_vel_xy"] = horizontal_velocities(ref.body_pos[:, feet], ref.fps)
    if foot_boxes is not None:
        idx, boxes = foot_boxes
        arrays["feet_z"] = reference_feet_heights(boxes.lowest_z(ref.body_pos[:, idx, 2], quat_z_row(ref.body_quat[:, idx])))
    return arrays


def reference_feet_heights(lowest_z):
    """(T, F) the feet's lowest points above the reference's own floor, m, from their world
    heights lowest_z (T, F): the floor is the median height of the lower foot, the gait
    ruler's (core.synthesis.gait.stance). A CVAE forecast's feet sink 1-2 cm on average (the
    bundled model's: its lower foot's median is 1.6 cm under z = 0), so its world heights
    would ask a simulated foot to stay on the floor while the forecast's lifts off, and its
    stance would be the longer by that; a clip's floor_shift has put its floor near z = 0."""
    return lowest_z - float(np.median(lowest_z.min(axis=1)))


def horizontal_velocities(body_pos, fps):
    """(T, B, 2) horizontal world velocity of each body over the step into each frame, m/s,
    from positions body_pos (T, B, 3) at `fps` Hz (frame 0 takes frame 1's)."""
    step = np.diff(body_pos[:, :, :2], axis=0) * fps
    return np.concatenate([step[:1], step], axis=0) if len(step) else np.zeros_like(body_pos[:, :, :2])


class ImitationEnv:
    """Batched imitation environment implementing the VecEnv protocol of core.ppo.rollout."""

    def __init__(self, humanoid, reference, config=None, reward=None, seed=0):
        self.config = config or EnvConfig()
        self.reward_config = reward or RewardConfig()
        cfg = self.config
        self.humanoid, self.ref = humanoid, reference
        self.model = humanoid.model
        m = self.model
        self.num_envs = cfg.num_envs
        self.datas = [mujoco.MjData(m) for _ in range(self.num_envs)]
        self.substeps = max(1, int(round(1.0 / (m.opt.timestep * cfg.policy_fps))))
        if abs(reference.fps - cfg.policy_fps) > 1e-6:
            raise ValueError(f"reference is at {reference.fps} Hz but the policy runs at {cfg.policy_fps} Hz")
        self.nh = m.nu
        self.body_ids = humanoid.body_ids
        self.parents = np.array([p.parent for p in humanoid.plan])
        self.ee = np.array(humanoid.end_effectors)
        self.feet = np.array([k for k, p in enumerate(humanoid.plan) if p.role == "foot"], dtype=int)
        self.velocity_feet = self.feet if self.reward_config.w_foot_vel > 0 and self.feet.size else None
        """The feet whose velocities the reward reads (tracking_arrays' feet), or None."""
        self.height_feet = ((self.feet, FootBoxes(m, self.body_ids[self.feet]))
                            if self.reward_config.w_foot_height > 0 and self.feet.size else None)
        """The feet whose heights the reward reads and their boxes (tracking_arrays' foot_boxes), or None."""
        self.heading_axis = humanoid.heading_axis if cfg.heading_axis == "auto" else None
        """Root-frame axis whose yaw is the heading (core.envs.frames.heading_quat; None: x)."""
        weight_n = humanoid.mass_kg * 9.81
        max_lift = None if cfg.residual_max_lift is None else cfg.residual_max_lift * weight_n
        max_push = None if cfg.residual_max_push is None else cfg.residual_max_push * weight_n
        self.residual = ResidualForces(cfg.residual_mode, cfg.residual_scale or weight_n, self._explicit_bodies(),
                                       cfg.contact_range_m, cfg.residual_unit_n, yaw_torque=cfg.implicit_yaw_torque,
                                       heading_axis=self.heading_axis, max_lift_n=max_lift,
                                       max_push_n=max_push)
        self.act_dim = self.nh + self.residual.dim
        self.obs_dim = 1 + 4 + self.nh + 3 + 3 + self.nh + 1 + self._target_dim()
        self.frames = reference.frames if not cfg.max_episode_frames else min(reference.frames, cfg.max_episode_frames + 1)
        if reference.frames < 3:
            raise ValueError(f"the clip has {reference.frames} frames at {reference.fps:g} Hz: too short to imitate")
        self._prepare_reference()
        self.rng = np.random.default_rng(seed)
        self.t = np.zeros(self.num_envs, dtype=int)
        self.start = np.zeros(self.num_envs, dtype=int)
        self.pool = ThreadPoolExecutor(cfg.num_threads) if cfg.num_threads > 1 and self.num_envs > 1 else None
        self.chunks = np.array_split(np.arange(self.num_envs), min(cfg.num_threads, self.num_envs))
        self.unstable_total = 0
        self.steps_taken = 0
        """Policy steps taken by each env since training began (the feedback base fades with it)."""
        self.failures = np.zeros(reference.frames)
        """(F,) recent failures per frame of the clip (config.adaptive_start)."""
        self.residual_weight_set = None
        """The residual term's weight as the learner's curriculum sets it (set_controls), or
        None: the reward config's (reward.residual_weight)."""
        self.auto_reset = True
        """Reset finished episodes inside step() (off for evaluation, which stops at the end)."""
        self.rewarded = True
        """Compute the reward in step() (off for evaluation and synthesis, which play a policy
        and learn nothing: the terms were 17 % of a synthesis step's time); off, step() returns
        zeros and no terms."""

    # ---- setup -------------------------------------------------------------------------
    def _explicit_bodies(self):
        plan = self.humanoid.plan
        names = self.config.explicit_bodies or [p.name for p in plan if p.role in DEFAULT_EXPLICIT_ROLES]
        known = {p.name: i for i, p in enumerate(plan)}
        bad = [n for n in names if n not in known]
        if bad:
            raise ValueError(f"explicit_bodies: unknown body {bad[0]!r}; bodies are {', '.join(known)}")
        self.explicit_plan_index = np.array([known[n] for n in names], dtype=int)
        return self.body_ids[self.explicit_plan_index] if self.config.residual_mode == "explicit" else []

    def _prepare_reference(self):
        ref = self.ref
        self.ref_arrays = tracking_arrays(ref, self.parents, self.heading_axis, self.velocity_feet, self.height_feet)
        if self.config.action_base == "fixed":
            lo, hi = ref.qpos[:, 7:].min(axis=0), ref.qpos[:, 7:].max(axis=0)
            self.fixed_base = (lo + hi) / 2
            self.fixed_scale = np.maximum((hi - lo) / 2 + 0.2, self.config.action_scale)

    def action_log_std(self, default, played=False):
        """(act_dim,) fixed log std per action dimension: `default` for the PD targets, the
        config's residual_log_std (if set) for the residual forces; played: the one once the
        clip has been played whole (residual_log_std_played, if set)."""
        cfg = self.config
        res = cfg.residual_log_std
        if played and cfg.residual_log_std_played is not None:
            res = cfg.residual_log_std_played
        res = default if res is None else res
        return [float(default)] * self.nh + [float(res)] * self.residual.dim

    # ---- VecEnv protocol ---------------------------------------------------------------
    def reset(self, seed=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        for i in range(self.num_envs):
            self._new_episode(i)
        return self._observe(self._gather())

    # ---- the reference, per env (a subclass may give every env its own, e.g. forecasts) ----
    def _new_episode(self, i):
        """Start env i's next episode at a random frame of the clip (or, with
        config.adaptive_start, shortly before a frame where episodes have been failing)."""
        self._reset_one(i, self._start_frame())

    def _start_frame(self):
        cfg, last = self.config, self.frames - 3
        if cfg.adaptive_start > 0 and self.failures.sum() > 0 and self.rng.random() < cfg.adaptive_start:
            fail = self.rng.choice(len(self.failures), p=self.failures / self.failures.sum())
            return int(np.clip(fail - round(cfg.adaptive_start_lead_s * cfg.policy_fps), 0, last))
        return int(self.rng.integers(0, self.frames - 2))

    def _count_failures(self, failed):
        """Remember the frames where episodes failed (for adaptive starts), older ones fading."""
        if not failed.any() or self.config.adaptive_start <= 0:
            return
        for frame in self.t[failed]:
            self.failures *= 1.0 - 1.0 / FAILURE_MEMORY
            self.failures[min(int(frame), len(self.failures) - 1)] += 1.0

    def _ref_now(self):
        """Reference quantities at each env's current frame: dict of (N, ...) arrays."""
        return {key: value[self.t] for key, value in self.ref_arrays.items()}

    def _ref_next_qpos(self):
        """(N, nq) reference qpos of the frame each env steps to."""
        return self.ref.qpos[np.minimum(self.t + 1, self.ref.frames - 1)]

    def _ref_targets(self):
        """(N, H) reference hinge angles of the frame each env steps to."""
        return self._ref_next_qpos()[:, 7:]

    def _advance(self):
        self.t = np.minimum(self.t + 1, self.ref.frames - 1)

    def _episode_end(self):
        """(N,) the episode reached its last frame."""
        return self.t >= self.frames - 1

    def _fall_height(self):
        """Root height below which an env has fallen (scalar or (N,))."""
        return self.ref.lowest_root_z - self.config.fall_margin_m

    def _flight_height(self):
        """Root height above which an env has left the ground for good (scalar or (N,)): none
        here, where the reference's own root height holds the humanoid down (the root term)."""
        return np.inf

    def _end_of_step(self, done):
        """Called after rewards and episode ends are known, before the next observation."""

    def _phase(self):
        """(N, 1) progress through the episode's reference."""
        return (self.t / max(self.ref.frames - 1, 1))[:, None]

    def reset_at(self, i, frame, noise=True):
        """Put env i at reference frame `frame` (with or without the start noise)."""
        self._reset_one(i, frame, noise)

    def _reset_one(self, i, frame, noise=True):
        self._place(i, self.ref.qpos[frame], self.ref.qvel[frame], noise)
        self.t[i] = self.start[i] = frame

    def _place(self, i, qpos, qvel, noise=True):
        """Set env i to a state (with the start noise), above the floor; returns the lift (m)."""
        d = self.datas[i]
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        if noise and self.config.init_noise > 0:
            d.qpos[7:] += self.rng.normal(0, self.config.init_noise, self.nh)
            d.qvel[:] += self.rng.normal(0, self.config.init_noise, self.model.nv)
        d.ctrl[:] = qpos[7:]
        # Mocap feet often dip into the floor: start above it, or contacts explode.
        mujoco.mj_kinematics(self.model, d)
        low = min(lowest_geom_z(self.model, d), 0.0)
        d.qpos[2] -= low
        mujoco.mj_forward(self.model, d)
        return -low

    def set_controls(self, residual_weight=None):
        """Settings the learner moves while it trains (core.jobs.curriculum), sent with the
        policy's weights each iteration: the residual term's weight (None: the config's)."""
        self.residual_weight_set = None if residual_weight is None else float(residual_weight)

    def state_dict(self):
        return {"rng": self.rng.bit_generator.state, "steps_taken": self.steps_taken, "failures": self.failures}

    def load_state_dict(self, state):
        if state and "rng" in state:
            self.rng.bit_generator.state = state["rng"]
        if state and "steps_taken" in state:
            self.steps_taken = int(state["steps_taken"])
        if state and "failures" in state and len(state["failures"]) == len(self.failures):
            self.failures = np.array(state["failures"], dtype=float)

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_envs, self.act_dim):
            raise ValueError(f"actions must have shape {(self.num_envs, self.act_dim)}, got {actions.shape}")
        actions = np.nan_to_num(actions, nan=0.0, posinf=0.0, neginf=0.0)
        pd_a, res_a = actions[:, :self.nh], actions[:, self.nh:]
        if self.config.action_base == "reference":
            targets = self._ref_targets() + self.config.action_scale * pd_a
        else:
            targets = self.fixed_base + self.fixed_scale * pd_a
        before = self._gather(bodies_only=True)
        wrench = self._residual_wrench(res_a, before)
        self._add_feedback_base(wrench, before)
        blown = self._physics(targets, wrench)
        self.steps_taken += 1
        self._advance()
        state = self._gather()
        if self.rewarded:
            reward, imitation, terms = self._reward(state, res_a, before)
        else:
            reward, imitation, terms = np.zeros(self.num_envs), np.zeros(self.num_envs), {}
        off_track = self._off_track(state)
        unstable = blown | ~np.isfinite(state["qpos"]).all(axis=1) | ~np.isfinite(state["qvel"]).all(axis=1) | (state["qacc"] > self.config.max_qacc)
        flew = state["qpos"][:, 2] > self._flight_height()
        fell = (state["qpos"][:, 2] < self._fall_height()) | flew | off_track
        end = self._episode_end()
        done = unstable | fell | end
        truncated = end & ~unstable & ~fell
        reward = np.where(unstable, 0.0, reward)
        imitation = np.where(unstable, 0.0, imitation)
        self._count_failures(fell | unstable)
        self._end_of_step(done)
        obs = self._observe(state)
        obs[unstable] = 0.0
        info = {"terms": terms, "imitation_reward": imitation, "truncated": truncated, "unstable": unstable,
                "residual_force": np.linalg.norm(wrench["force"], axis=2).sum(axis=1), "terminal_obs": obs.copy(),
                "fell": fell, "flew": flew, "off_track": off_track, "residual_vectors": wrench["force"], "residual_points": wrench["point"]}
        self.unstable_total += int(unstable.sum())
        if done.any() and self.auto_reset:
            for i in np.flatnonzero(done):
                self._new_episode(i)
            fresh = self._gather()
            obs[done] = self._observe(fresh)[done]
        return obs.astype(np.float32), reward, done, info

    # ---- internals ---------------------------------------------------------------------
    def _off_track(self, state):
        """(N,) bool: the mean body position error to the reference frame is above
        config.max_tracking_error_m (never when that is 0)."""
        limit = self.config.max_tracking_error_m
        if not limit:
            return np.zeros(self.num_envs, dtype=bool)
        error = np.linalg.norm(state["xpos"] - self._ref_now()["body_pos"], axis=2).mean(axis=1)
        return error > limit

    def _residual_wrench(self, res_a, state):
        idx = self.explicit_plan_index if self.config.residual_mode == "explicit" else np.array([0])
        return self.residual.wrenches(res_a, state["qpos"][:, 3:7], state["xpos"][:, idx], state["xmat"][:, idx],
                                      state["xipos"][:, idx])

    def feedback_weight(self):
        """How much of the feedback base acts now: 1 at the start of training, 0 after
        config.feedback_fade_steps steps (0 always when it is off)."""
        cfg = self.config
        if cfg.feedback_base_hz <= 0 or cfg.residual_mode != "implicit":
            return 0.0
        return max(0.0, 1.0 - self.steps_taken / max(cfg.feedback_fade_steps, 1))

    def _add_feedback_base(self, wrench, state):
        """Add the fading PD pull of the root toward the reference's next frame to the
        implicit wrench (core.envs.feedback); it counts as residual force."""
        weight = self.feedback_weight()
        if weight <= 0:
            return
        qvel = np.array([d.qvel for d in self.datas])
        root_dofs = self.model.dof_Madr[:6]
        inertia = np.array([d.qM[root_dofs] for d in self.datas])
        force, local = root_feedback(state["qpos"], qvel, self._ref_next_qpos(), self._ref_now()["qvel"], inertia,
                                     self.config.feedback_base_hz)
        force, local = weight * force, weight * local
        wrench["force"] = wrench["force"] + force[:, None]
        wrench["torque"] = wrench["torque"] + rotate(state["qpos"][:, 3:7], local)[:, None]
        wrench["qfrc_root"] = wrench["qfrc_root"] + np.concatenate([force, local], axis=1)

    def _physics(self, targets, wrench):
        m, n = self.model, self.substeps
        qfrc, xfrc = wrench.get("qfrc_root"), wrench.get("xfrc")
        bodies = self.residual.body_ids
        blown = np.zeros(self.num_envs, dtype=bool)

        def run(chunk):
            for i in chunk:
                d = self.datas[i]
                d.ctrl[:] = targets[i]
                if qfrc is not None:
                    d.qfrc_applied[0:6] = qfrc[i]
                if xfrc is not None:
                    d.xfrc_applied[bodies] = xfrc[i]
                before = d.warning[BADQACC].number
                mujoco.mj_step(m, d, nstep=n)
                # MuJoCo resets a blown-up simulation itself (and warns): count it as unstable.
                blown[i] = d.warning[BADQACC].number != before
                # mj_step leaves positions of the last substep's start: bring them up to date.
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)

        if self.pool is None:
            run(range(self.num_envs))
        else:
            list(self.pool.map(run, self.chunks))
        return blown

    def _gather(self, bodies_only=False):
        # Stack whole arrays, then pick the bodies once: one fancy index per field instead of
        # one per env (half the cost at 16 envs; bench/bench_throughput.py).
        ids, ds = self.body_ids, self.datas
        out = {"qpos": np.array([d.qpos for d in ds]), "xpos": np.array([d.xpos for d in ds])[:, ids],
               "xmat": np.array([d.xmat for d in ds])[:, ids].reshape(self.num_envs, -1, 3, 3),
               "xipos": np.array([d.xipos for d in ds])[:, ids]}
        if bodies_only:
            return out
        out["qvel"] = np.array([d.qvel for d in ds])
        out["xquat"] = np.array([d.xquat for d in ds])[:, ids]
        out["com"] = np.array([d.subtree_com[ids[0]] for d in ds])
        out["qacc"] = np.abs(np.array([d.qacc for d in ds])).max(axis=1)
        return out

    def _observe(self, s):
        qpos, qvel = s["qpos"], s["qvel"]
        root_q = qpos[:, 3:7]
        head = heading_quat(root_q, self.heading_axis)
        dehead = quat_mul(quat_conj(head), root_q)
        if self.config.canonical_tilt:  # one sign for one rotation (EnvConfig.canonical_tilt)
            dehead = dehead * np.where(dehead[:, :1] < 0.0, -1.0, 1.0)
        lin = inverse_rotate(head, qvel[:, 0:3])
        return np.concatenate([qpos[:, 2:3], dehead, qpos[:, 7:], lin, qvel[:, 3:6], qvel[:, 6:], self._phase(),
                               self._target_obs(s, head)], axis=1)

    def _target_dim(self):
        return self.nh + 1 + 3 + 2 if self.config.observe_target else 0

    def _target_obs(self, s, head):
        """(N, target_dim) the reference frame each env steps to, seen from the humanoid (see
        the module docstring); head: (N, 4) the humanoid's heading quaternions."""
        qpos = s["qpos"]
        if not self.config.observe_target:
            return np.zeros((qpos.shape[0], 0))
        target = self._ref_next_qpos()
        yaw = heading_difference(head, heading_quat(target[:, 3:7], self.heading_axis))
        return np.concatenate([tracking_obs(qpos, target, head), np.sin(yaw)[:, None], np.cos(yaw)[:, None]], axis=1)

    def _reward(self, s, res_a, before):
        """(total (N,), imitation without the residual term (N,), {term: (N,)}); s: the state
        after the step, before: the one it started from (bodies only, for the feet's velocity)."""
        rc, ref = self.reward_config, self._ref_now()
        qpos, qvel = s["qpos"], s["qvel"]
        root_q = qpos[:, 3:7]
        head = heading_quat(root_q, self.heading_axis)
        sim_local = R.local_quats(s["xquat"], self.parents)
        sim_ee = inverse_rotate(head[:, None], s["xpos"][:, self.ee] - qpos[:, None, :3])
        terms = {
            "pose": R.pose_term(sim_local, ref["local"], rc.k_pose),
            "vel": R.velocity_term(qvel[:, 6:], ref["qvel"][:, 6:], rc.k_vel),
            "ee": R.end_effector_term(sim_ee, ref["ee_rel"], rc.k_ee),
            "root": R.root_term(qpos[:, 2], ref["qpos"][:, 2], root_q, ref["qpos"][:, 3:7], rc.k_root),
            "root_vel": R.root_velocity_term(inverse_rotate(head, qvel[:, 0:3]), ref["lin_vel"], qvel[:, 3:6],
                                             ref["ang_vel"], rc.k_root_vel),
            "com": R.com_term(s["com"], ref["com"], rc.k_com),
            "root_xy": R.root_xy_term(qpos[:, :2], ref["qpos"][:, :2], rc.k_root_xy),
            "heading": R.heading_term(heading_difference(head, heading_quat(ref["qpos"][:, 3:7], self.heading_axis)),
                                      rc.k_heading),
        }
        if self.velocity_feet is not None:
            feet = self.velocity_feet
            feet_vel = (s["xpos"][:, feet, :2] - before["xpos"][:, feet, :2]) * self.config.policy_fps
            terms["foot_vel"] = R.foot_velocity_term(feet_vel, ref["feet_vel_xy"], rc.k_foot_vel)
        if self.height_feet is not None:
            feet, boxes = self.height_feet
            sim_z = boxes.lowest_z(s["xpos"][:, feet, 2], s["xmat"][:, feet, 2, :])
            terms["foot_height"] = R.foot_height_term(sim_z, ref["feet_z"], rc.k_foot_height)
        weights = {"pose": rc.w_pose, "vel": rc.w_vel, "ee": rc.w_ee, "root": rc.w_root, "root_vel": rc.w_root_vel,
                   "com": rc.w_com, "root_xy": rc.w_root_xy, "heading": rc.w_heading, "foot_vel": rc.w_foot_vel,
                   "foot_height": rc.w_foot_height}
        imitation = R.combine(terms, weights)
        if self.config.residual_mode != "off":
            terms["residual"] = R.residual_term(self.residual.regularized(res_a), rc.k_residual)
            w_residual = rc.residual_weight(self.steps_taken) if self.residual_weight_set is None else self.residual_weight_set
            total = R.combine(terms, {**weights, "residual": w_residual})
        else:
            total = imitation
        return total, imitation, terms
