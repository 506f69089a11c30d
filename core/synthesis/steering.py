"""Steering a synthesis toward a walking speed: which of the kinematic policy's futures to
play, and how fast.

    steer = SpeedSteering(data_speed(problem))          # the training clips' median speed
    pick = steer.pick(feats, layout)                    # (K, B, f, D) forecasts -> (B,) index
    played = steer.played(feats[pick[b], b], layout)    # (f, D), or quickened: (floor(f / tempo), D)

At every segment the CVAE draws `candidates` futures from the simulated past (samples of its
prior, as it would draw one), and the character tracks the one whose mean root speed is
nearest the target. If that one is still slower than the target, it is played up to
`max_tempo` times as fast: the same poses and path in less time, so the segment is shorter
and the next forecast starts sooner. Nothing is retrained.

Why: in closed loop the character walks slower than the data. The CVAE on its own forecasts
(kinematic only, 8 characters x 60 segments) walks at 1.09 m/s, near the walks' 1.12; fed the
simulated past it forecasts 0.95 and the humanoid tracks that at 0.93 (bundled model, seed 0,
600 s). The simulated steps are a little shorter than the forecast's, and the model
continues the gait it is shown. The draws of one past differ little in speed (the past
decides it), so the choice alone moves the walk by a few per cent: seed 0 x 600 s, 0.930 m/s
with one draw, 0.961 with 4, 0.969 with 8, 0.970 with 16. Playing the chosen future faster
closes the loop: the simulated past is then as fast as the data's, and the CVAE continues
that. 8 draws with a tempo of at most 1.15 / 1.3 / 1.5: 1.079 / 1.105 / 1.105 m/s (seed 0;
seed 3: 0.923 at 1.0, 1.044 / 1.100 / 1.104), 0 falls, residual force +1 %, skating 0.37 ->
0.39 m/s. Above 1.3 nothing more is gained: the control policy does not keep up.

Straightening (`straighten`, a gain): the bundled model's characters drift left, +0.06 to
+0.09 rad/s over 600 s (a circle of about 15 m), as the data does pooled (+0.12, its tight
turns) but not its straight walks. The draws of one past differ little in turning (0.012 rad/s
apart on average), so choosing among them cannot straighten the walk; instead each played
forecast's yaw rate is lowered by gain x the character's mean turning over the last ~20 s
(DriftAverage), which bends its root path the other way and leaves its poses as drawn. That
halves the drift at a gain of 4 (+0.028 to +0.043 rad/s), and no more than that: the control
policy turns left of what it tracks (at gain 4 the played forecasts turn right at -0.035 rad/s
on average, the humanoid left at +0.035), and each segment starts from the humanoid's own
heading, so that lean is never taken back.
"""
import dataclasses

import numpy as np

DEFAULT_CANDIDATES = 8
"""Futures drawn per segment. The CVAE's forward pass is a small part of a step's cost."""
DEFAULT_MAX_TEMPO = 1.3
"""The most a chosen future is sped up by (module docstring: faster gains nothing)."""
MAX_TEMPO_LIMIT = 3.0
"""The setting's bound: at 3 a forecast of 2 s plays in 0.67 s, a motion the CVAE did not make."""
DEFAULT_RUN_GUARD_M = 0.10
"""The run guard's margin above the fall line, m (core.synthesis.run_guard; 0: off)."""
RUN_GUARD_LIMIT_M = 1.0
"""The setting's bound: a margin of 1 m puts every standing character within it."""
DEFAULT_STRAIGHTEN = 4.0
"""Gain of the drift feedback (SpeedSteering.straighten; 0: off). The bundled model, seeds 0-4
x 600 s, gains 0 / 1 / 2 / 4 / 8: mean net turning +0.072 / 0.060 / 0.042 / 0.034 / 0.027 rad/s
(seed range at 4: +0.028..+0.043, at 0: +0.061..+0.094), skating 0.425 / 0.427 / 0.425 / 0.426 /
0.430 m/s, right-foot stance 63.4 / 63.6 / 63.8 / 63.8 / 64.4 %, 0 falls each, residual force
17.7 % each; 40 run starts x 15 s: 4 falls at gains 0 and 2, 5 at 4 (seed 24, which walks on
at 0). Past 4 the turning falls little and the skating rises (module docstring: why)."""
STRAIGHTEN_LIMIT = 10.0
"""The setting's bound: at 8 the turning hardly fell further and the skating rose."""
DRIFT_TIME_S = 20.0
"""Time constant of a character's turning average (DriftAverage): longer than a turn of the
data (a few seconds), shorter than the minutes a steady drift goes on for."""
MAX_TURN_CORRECTION = 0.3
"""The most a forecast's yaw rate is offset by, rad/s: a walk of 1.1 m/s on a circle of 3.7 m
radius, still a walk the data has (38_03 jogs at 1.1 rad/s)."""


def forecast_speeds(feats, layout):
    """feats (..., f, D) forecast features -> (...,) mean horizontal root speed, m/s."""
    return np.linalg.norm(np.asarray(feats)[..., layout.vel][..., :2], axis=-1).mean(axis=-1)


def clip_speeds(clips, indices):
    """Mean horizontal root speed (m/s, gait's speed_m_s) of each of `clips` (ClipData) named by `indices`."""
    from .gait import root_speeds

    return np.array([float(root_speeds(clips.qpos[i], clips.fps).mean()) for i in indices])


def quickened(feats, tempo, layout):
    """The forecast played `tempo` (>= 1) times as fast: feats (f, D) -> (L, D), L = floor(f / tempo).

    Frame k (1-based, at k / fps s after the segment's start) is the forecast's pose at
    k * tempo frames (linear interpolation between frames; rot6 is re-orthonormalised where
    it is decoded), and its root velocity (m/s) and yaw rate (rad/s) are multiplied by tempo,
    so `to_qpos` integrates about the same path, covered in 1 / tempo of the time."""
    feats = np.asarray(feats, float)
    f = feats.shape[0]
    n = max(1, int(np.floor(f / tempo + 1e-9)))
    at = np.clip(np.arange(1, n + 1) * tempo - 1.0, 0.0, f - 1.0)  # original frame index of each new frame
    lo = np.floor(at).astype(int)
    hi = np.minimum(lo + 1, f - 1)
    w = (at - lo)[:, None]
    out = feats[lo] * (1.0 - w) + feats[hi] * w
    out[:, layout.vel] *= tempo
    out[:, layout.yaw_rate] *= tempo
    return out


def data_speed(problem):
    """The median of the training clips' mean speeds, m/s (the bundled set: its walks, 32 of
    41 clips, so a walking pace: 1.20 m/s)."""
    return float(np.median(clip_speeds(problem.clips, problem.train)))


@dataclasses.dataclass(frozen=True)
class SpeedSteering:
    """Choose, of `candidates` forecasts per segment, the one nearest `speed_m_s`, and play it
    up to `max_tempo` times as fast while it is slower than that (1: as drawn); a running
    character that sinks to within `run_guard_m` of the fall line slows to a walk
    (core.synthesis.run_guard; 0: it runs on, and may fall)."""

    speed_m_s: float
    candidates: int = DEFAULT_CANDIDATES
    max_tempo: float = DEFAULT_MAX_TEMPO
    run_guard_m: float = DEFAULT_RUN_GUARD_M
    straighten: float = DEFAULT_STRAIGHTEN
    """Gain g of the drift feedback: each forecast turns g times the character's recent mean
    turning (DriftAverage) less, up to MAX_TURN_CORRECTION rad/s (0: as drawn). Were the
    humanoid to follow its forecasts' heading, a steady drift b would become b / (1 + g); it
    leans off them, and gain 4 halves the bundled model's drift (DEFAULT_STRAIGHTEN)."""

    def __post_init__(self):
        if not (np.isfinite(self.speed_m_s) and self.speed_m_s >= 0):
            raise ValueError(f"steering speed must be a finite number >= 0 m/s, got {self.speed_m_s!r}")
        if int(self.candidates) != self.candidates or self.candidates < 1:
            raise ValueError(f"steering candidates must be a whole number >= 1, got {self.candidates!r}")
        if not (np.isfinite(self.max_tempo) and 1.0 <= self.max_tempo <= MAX_TEMPO_LIMIT):
            raise ValueError(f"steering max_tempo must be a number from 1 to {MAX_TEMPO_LIMIT:g}, got {self.max_tempo!r}")
        if not (np.isfinite(self.run_guard_m) and 0 <= self.run_guard_m <= RUN_GUARD_LIMIT_M):
            raise ValueError(f"steering run_guard_m must be a margin from 0 (off) to {RUN_GUARD_LIMIT_M:g} m, "
                             f"got {self.run_guard_m!r}")
        if not (np.isfinite(self.straighten) and 0 <= self.straighten <= STRAIGHTEN_LIMIT):
            raise ValueError(f"steering straighten must be a gain from 0 (off) to {STRAIGHTEN_LIMIT:g}, "
                             f"got {self.straighten!r}")

    def pick(self, feats, layout):
        """feats (K, B, f, D) -> (B,) index of the forecast to play for each character."""
        return np.abs(forecast_speeds(feats, layout) - self.speed_m_s).argmin(axis=0)

    def tempo(self, feats, layout):
        """feats (f, D), the chosen forecast -> the factor (1 .. max_tempo) to play it faster by."""
        speed = float(forecast_speeds(feats, layout))
        if self.max_tempo <= 1.0 or speed <= 1e-6:  # a character standing still is not sped up
            return 1.0
        return float(np.clip(self.speed_m_s / speed, 1.0, self.max_tempo))

    def turn_correction(self, drift_rad_s):
        """A character's mean turning (rad/s, + left) -> the yaw rate (rad/s) its next forecast
        turns less: straighten x drift, within +-MAX_TURN_CORRECTION."""
        return float(np.clip(self.straighten * drift_rad_s, -MAX_TURN_CORRECTION, MAX_TURN_CORRECTION))

    def played(self, feats, layout, drift_rad_s=0.0):
        """feats (f, D), the chosen forecast -> the features to play: as drawn, or quickened by
        its tempo, and turned less by turn_correction(drift_rad_s) (the root path bends the
        other way; the poses are the forecast's)."""
        tempo = self.tempo(feats, layout)
        out = quickened(feats, tempo, layout) if tempo > 1.0 else feats
        correction = self.turn_correction(drift_rad_s)
        if correction:
            out = np.array(out, float)
            out[:, layout.yaw_rate] -= correction
        return out


class DriftAverage:
    """Each character's mean turning, rad/s (+ left), averaged over the segments it played
    with an exponential window of DRIFT_TIME_S: the drift SpeedSteering.straighten feeds back.

        drift = DriftAverage(n)
        drift.segment_start(i, heading_rad, now_s, restarted)   # at each new segment of character i
        drift.value[i]                                          # its mean turning so far

    A segment's turning is the heading change from its start to the next one's over the time
    between them; the pelvis sways a few hundredths of a radian within a step, which the window
    averages out. A restart (a new episode, a fall) starts a new segment without a turning."""

    def __init__(self, n, time_s=DRIFT_TIME_S):
        self.time_s = float(time_s)
        self.value = np.zeros(n)
        self._heading = np.zeros(n)
        self._start_s = np.full(n, np.nan)  # nan: no segment started in this episode yet

    def segment_start(self, i, heading_rad, now_s, restarted=False):
        """Character i starts a segment at `now_s` (s, its clock) facing `heading_rad`."""
        elapsed = now_s - self._start_s[i]
        if not restarted and elapsed > 0:
            turn = float(np.angle(np.exp(1j * (heading_rad - self._heading[i])))) / elapsed  # wrapped
            self.value[i] += (1.0 - np.exp(-elapsed / self.time_s)) * (turn - self.value[i])
        self._heading[i], self._start_s[i] = heading_rad, now_s
