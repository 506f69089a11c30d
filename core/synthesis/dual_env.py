"""The control half of dual-policy control: an RFC policy that tracks kinematic forecasts.

Each episode starts at a random frame of a training clip with its real past (p frames);
the kinematic policy forecasts f frames from that past, the control policy tracks them, and
every f steps the next forecast starts from the *simulated* past, n segments per episode
(Alg. 1); or, when that past runs faster than env.reference_past_above_m_s, from the
reference the humanoid has just tracked (a simulated run is a past the CVAE never saw).
The action is a residual on the forecast joint angles (u = q_hat + du, the imitation env's
'reference' action base) plus the residual forces. The observation is the
imitation env's (humanoid state, phase in the segment) plus the reference state: the next
forecast frame's hinge angles relative to the current ones, its root height, and its root
position relative to the humanoid's, in the heading frame; and the latent code z the
segment's forecast was decoded from (Alg. 1: the state holds x_t, x-hat_t and z), so the
policy knows which of the CVAE's futures it is tracking. Training draws one future per
segment; synthesis may draw several, track the one nearest a speed, and play it faster when
it is slower than that, in a segment of fewer frames, turned against the humanoid's recent
drift (`steering`, core.synthesis.steering),
and cut a segment short to forecast a walk for a runner about to fall (core.synthesis.run_guard).
"""
import functools

import mujoco
import numpy as np

from ..envs.imitation import ImitationEnv, tracking_arrays, tracking_obs
from ..kinematic.poses import moved_to, root_start
from .gait import root_speeds
from .run_guard import WalkMatcher, is_running
from .segments import reference_from_qpos
from .steering import DriftAverage

FAILED_PASTS = 128
"""Pasts an adaptive start draws from: those of the last this many failed segments."""


class DualEnv(ImitationEnv):
    """VecEnv of control policies tracking forecasts (same protocol as ImitationEnv)."""

    def __init__(self, humanoid, clips, train_indices, forecaster, config=None, reward=None, seed=0,
                 segments=5, lift_m=0.0):
        """clips: core.kinematic.dataset.ClipData (unlifted qpos at the policy rate);
        forecaster: core.kinematic.models.Forecaster; lift_m: metres added to the data's and
        the forecasts' heights so that feet meet the floor; segments: forecasts per episode
        (0: never ends, for synthesis)."""
        self.clips, self.forecaster, self.lift = clips, forecaster, float(lift_m)
        self.past, self.future = forecaster.past, forecaster.future
        self.train = [i for i in train_indices if clips.qpos[i].shape[0] > self.past + 1]
        if not self.train:
            raise ValueError(f"no training clip is longer than the kinematic policy's past ({self.past} frames)")
        self.segments = int(segments)
        first = clips.qpos[self.train[0]].copy()
        first[:, 2] += self.lift
        ref = reference_from_qpos(humanoid, first, clips.fps)
        data_low = min(float(clips.qpos[i][:, 2].min()) for i in self.train) + self.lift
        data_high = max(float(clips.qpos[i][:, 2].max()) for i in self.train) + self.lift
        super().__init__(humanoid, ref, config, reward, seed)
        self.fall_z = data_low - self.config.fall_margin_m
        self.flight_z = data_high + self.config.fall_margin_m
        n = self.num_envs
        self.history = np.zeros((n, self.past, self.model.nq))
        self.seg = {}
        self.k = np.zeros(n, dtype=int)
        self.seg_len = np.full(n, self.future)  # frames of each env's segment (fewer when played faster)
        self.seg_count = np.zeros(n, dtype=int)
        self.scratch = mujoco.MjData(self.model)
        self.z = np.zeros((n, forecaster.z_dim))
        self.forecast_seed = int(seed) * 1_000_003
        self._pending = []
        self.steering = None
        """core.synthesis.steering.SpeedSteering, or None: one draw per segment (training)."""
        self.drift = DriftAverage(n)
        """Each env's recent mean turning, which steering.straighten feeds back."""
        self.walk_to = {}
        """Env -> the walk past (p, nq) its next segment is forecast from (the run guard's)."""
        self.guarded = np.zeros(n, dtype=bool)
        """Each env's current segment is a run guard's walk (and is not cut again)."""
        self.guards = 0
        """Segments the run guard has cut (core.synthesis.run_guard)."""
        self.seg_past = np.zeros((2, n, self.past, self.model.nq))
        """The pasts the current [0] and previous [1] segment of each env were forecast from
        (p frames of unlifted qpos, simulated or the reference's: _forecast_past; set by
        _forecast; [1] is the episode's only while seg_count > 0)."""
        self.failed_pasts = np.zeros((FAILED_PASTS, self.past, self.model.nq), dtype=np.float32)
        self.failed_count = 0
        """Failed segments seen (config.adaptive_start); the last FAILED_PASTS pasts are kept."""

    # ---- episodes and segments -----------------------------------------------------------
    def _new_episode(self, i, in_place=False):
        """Env i from the past of a random frame of a random training clip, or (training with
        config.adaptive_start) from the simulated past of a segment that recently failed."""
        share, kept = self.config.adaptive_start, min(self.failed_count, FAILED_PASTS)
        if not in_place and share > 0 and kept and self.rng.random() < share:
            past = self.failed_pasts[self.rng.integers(kept)].astype(np.float64)
        else:
            c = self.train[self.rng.integers(len(self.train))]
            q = self.clips.qpos[c]
            s = int(self.rng.integers(self.past, q.shape[0]))
            past = q[s - self.past:s]
            if in_place:
                past = moved_to(past, *root_start(self.datas[i].qpos))
        self.start_from_past(i, past)
        self._pending.append(i)  # forecast in one batch with the other new episodes (see _observe)

    def restart_in_place(self, i):
        """A new episode for env i from a fresh stretch of the data, moved on the floor to
        where env i's humanoid is and turned to its heading: a synthesized character that
        falls gets up where it fell, instead of jumping to the data's coordinates (~1.5 m)."""
        self._new_episode(i, in_place=True)

    def start_from_past(self, i, past_qpos, noise=True):
        """Env i at the last frame of `past_qpos` (p, nq, unlifted data coordinates), with
        that past as its history; the velocity is the last frames' finite difference."""
        qvel = np.zeros(self.model.nv)
        mujoco.mj_differentiatePos(self.model, qvel, 1.0 / self.clips.fps, past_qpos[-2], past_qpos[-1])
        start = past_qpos[-1].copy()
        start[2] += self.lift
        extra = self._place(i, start, qvel, noise)
        self.history[i] = past_qpos
        self.history[i, :, 2] += extra  # keep the past consistent with the (possibly lifted) state
        self.seg_count[i] = 0

    def _count_failures(self, failed):
        """Keep the pasts that failed segments started from (config.adaptive_start): the
        current segment's, or the one before when the fall came within adaptive_start_lead_s
        of its start (its start may already be falling). A failure late in a long episode is
        charged to the segment it happened in, not to where the episode started."""
        if not failed.any() or self.config.adaptive_start <= 0:
            return
        lead = round(self.config.adaptive_start_lead_s * self.config.policy_fps)
        for i in np.flatnonzero(failed):
            which = 1 if self.k[i] < lead and self.seg_count[i] > 0 else 0
            self.failed_pasts[self.failed_count % FAILED_PASTS] = self.seg_past[which, i]
            self.failed_count += 1

    def _forecast_past(self, i):
        """The past (p, nq) env i's next segment is forecast from: its simulated past, or (a
        segment after the episode's first, config.reference_past_above_m_s) the reference it
        has just tracked, when the simulated past runs faster than that setting. The reference
        past is the segment's frames (frame 0: the humanoid's state at the segment's start),
        preceded by the simulated frames before that start when the segment was shorter than
        p, and turned and moved so that its last frame's root stands where the humanoid's does."""
        if i in self.walk_to:
            return self.walk_to.pop(i)
        above = self.config.reference_past_above_m_s
        sim = self.history[i]
        if above is None or self.seg_count[i] == 0 or root_speeds(sim, self.clips.fps).mean() <= above:
            return sim
        tracked = self.seg["qpos"][i, :self.seg_len[i] + 1].copy()
        tracked[:, 2] -= self.lift
        before = max(0, self.past - tracked.shape[0])  # simulated frames before the segment's start
        return moved_to(np.concatenate([sim[:before], tracked])[-self.past:], *root_start(sim[-1]))

    def _forecast(self, envs):
        """New segments for `envs` from their pasts (_forecast_past), batched through the model."""
        from ..kinematic.poses import PoseLayout, features, to_qpos

        fps = self.clips.fps
        self.guarded[envs] = [i in self.walk_to for i in envs]
        pasts = [self._forecast_past(i) for i in envs]
        past = np.stack([features(p, fps) for p in pasts]).astype(np.float32)
        self.forecast_seed += 1
        draws = self.steering.candidates if self.steering else 1
        feats, z = self.forecaster(past, draws, seed=self.forecast_seed, return_z=True)  # (K, B, f, D), (K, B, z_dim)
        layout = PoseLayout.for_nq(self.model.nq)
        pick = self.steering.pick(feats, layout) if self.steering else 0
        chosen = np.arange(len(envs))
        feats, self.z[envs] = feats[pick, chosen], z[pick, chosen]  # (B, f, D), (B, z_dim)
        for b, i in enumerate(envs):
            self.seg_past[1, i] = self.seg_past[0, i]
            self.seg_past[0, i] = pasts[b]
            xy, h = root_start(self.history[i, -1])
            played = feats[b]
            if self.steering:
                self.drift.segment_start(i, h, self.steps_taken / fps, restarted=self.seg_count[i] == 0)
                played = self.steering.played(played, layout, self.drift.value[i])
            q = to_qpos(played, fps, xy, h)
            self.seg_len[i] = q.shape[0]
            seg_q = np.concatenate([self.datas[i].qpos[None].copy(), q], axis=0)
            seg_q[1:, 2] += self.lift
            arrays = tracking_arrays(reference_from_qpos(self.humanoid, seg_q, fps, self.scratch), self.parents,
                                     self.heading_axis, self.velocity_feet, self.height_feet)
            for key, value in arrays.items():
                pad = self.future + 1 - value.shape[0]  # a quickened segment: its last frame repeated
                if pad:
                    value = np.concatenate([value, np.repeat(value[-1:], pad, axis=0)], axis=0)
                if key not in self.seg:
                    self.seg[key] = np.zeros((self.num_envs,) + value.shape)
                self.seg[key][i] = value
            self.k[i] = 0

    # ---- ImitationEnv hooks ----------------------------------------------------------------
    def _ref_now(self):
        idx = (np.arange(self.num_envs), self.k)
        return {key: value[idx] for key, value in self.seg.items()}

    def _ref_next_qpos(self):
        return self.seg["qpos"][np.arange(self.num_envs), np.minimum(self.k + 1, self.seg_len)]

    def _advance(self):
        self.k = np.minimum(self.k + 1, self.seg_len)
        now = np.array([d.qpos for d in self.datas])
        now[:, 2] -= self.lift
        self.history = np.concatenate([self.history[:, 1:], now[:, None]], axis=1)

    def _episode_end(self):
        if self.segments <= 0:
            return np.zeros(self.num_envs, dtype=bool)
        return (self.k >= self.seg_len) & (self.seg_count >= self.segments - 1)

    def _fall_height(self):
        return self.fall_z

    def _flight_height(self):
        """Leaving the data's band of root heights upwards ends an episode like a fall: a
        forecast starts from the simulated past, so a humanoid that the residual forces lift
        off is forecast to stay up there, and without this end it learns to fly (seen: 18 m
        up, spinning at 40 rad/s, until the simulation blew up)."""
        return self.flight_z

    def _end_of_step(self, done):
        due = np.flatnonzero((self.k >= self.seg_len) & ~done)
        if due.size:
            self.seg_count[due] += 1
            self._forecast(list(due))
        self._guard_runs(done)

    def _guard_runs(self, done):
        """The run guard (core.synthesis.run_guard; steering.run_guard_m): a running env whose
        root has sunk to within the margin of the fall line, in a segment that is not already
        a guard's walk, starts a new segment now, forecast from the best-matching walk."""
        margin = self.steering.run_guard_m if self.steering is not None else 0.0
        if margin <= 0:
            return
        low = self.history[:, -1, 2] + self.lift < self.fall_z + margin
        envs = [i for i in np.flatnonzero(low & ~done & ~self.guarded & (self.k > 0))
                if is_running(self.history[i], self.clips.fps)]
        if not envs or self._walk_matcher is None:  # no walk to slow to: the runner runs on
            return
        for i in envs:
            self.walk_to[i] = self._walk_matcher.past_for(self.history[i])
        self.seg_count[envs] += 1
        self.guards += len(envs)
        self._forecast(envs)

    @functools.cached_property
    def _walk_matcher(self):
        """The training walks the run guard slows a runner to (None: the clips hold none); built
        the first time a guard is due, so training, which never guards, never builds it."""
        return WalkMatcher.of(self.clips, self.train, self.past)

    def _phase(self):
        return (self.k / self.seg_len)[:, None]

    def _observe(self, s):
        if self._pending:
            envs, self._pending = self._pending, []
            self._forecast(envs)
        return super()._observe(s)

    def _target_dim(self):
        return self.nh + 4 + self.forecaster.z_dim

    def _target_obs(self, s, head):
        """The forecast frame the policy steps to (imitation.tracking_obs) and the segment's z:
        (N, H + 4 + z_dim)."""
        return np.concatenate([tracking_obs(s["qpos"], self._ref_next_qpos(), head), self.z], axis=1)

    def state_dict(self):
        kept = min(self.failed_count, FAILED_PASTS)
        return {**super().state_dict(), "failed_pasts": self.failed_pasts[:kept], "failed_count": self.failed_count}

    def load_state_dict(self, state):
        super().load_state_dict(state)
        pasts = np.asarray((state or {}).get("failed_pasts", np.zeros((0,))), dtype=np.float32)
        if pasts.ndim == 3 and pasts.shape[1:] == self.failed_pasts.shape[1:] and len(pasts) <= FAILED_PASTS:
            self.failed_pasts[:len(pasts)] = pasts
            self.failed_count = int(state.get("failed_count", len(pasts)))

    def reset(self, seed=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
            self.forecast_seed = int(seed) * 1_000_003
        self.drift = DriftAverage(self.num_envs)
        for i in range(self.num_envs):
            self._new_episode(i)
        return self._observe(self._gather())
