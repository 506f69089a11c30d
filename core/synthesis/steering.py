"""Steering a synthesis toward a walking speed by choosing among the kinematic policy's futures.

    steer = SpeedSteering.toward_data(problem)          # the training clips' median speed
    pick = steer.pick(feats, layout)                    # (K, B, f, D) forecasts -> (B,) index

At every segment the CVAE draws `candidates` futures from the simulated past (samples of its
prior, as it would draw one), and the character tracks the one whose mean root speed is
nearest the target. Nothing is retrained: every forecast is still one the model could have
made from that past, and the control policy tracks it as it learned to.

Why: in closed loop the character walks slower than the data. The CVAE on its own forecasts
(kinematic only, 8 characters x 60 segments) walks at 1.09 m/s, near the walks' 1.12; fed the
simulated past it forecasts 0.95 and the humanoid tracks that at 0.93 (bundled model, seed 0,
600 s). The simulated steps are a little shorter than the forecast's, and the model
continues the gait it is shown. The draws of one past differ little in speed (the past
decides it), so the choice moves the walk by a few per cent, not more: measured on seed 0
x 600 s, 0.930 m/s with one draw, 0.961 with 4, 0.970 with 16 (and 0.969 with 8 draws
aiming at 1.5 m/s). It is a nudge toward the data, not a speed control.
"""
import dataclasses

import numpy as np

DEFAULT_CANDIDATES = 8
"""Futures drawn per segment. The CVAE's forward pass is a small part of a step's cost."""


def forecast_speeds(feats, layout):
    """feats (..., f, D) forecast features -> (...,) mean horizontal root speed, m/s."""
    return np.linalg.norm(np.asarray(feats)[..., layout.vel][..., :2], axis=-1).mean(axis=-1)


def clip_speeds(clips, indices):
    """Mean horizontal root speed (m/s, gait's speed_m_s) of each of `clips` (ClipData) named by `indices`."""
    from .gait import root_speeds

    return np.array([float(root_speeds(clips.qpos[i], clips.fps).mean()) for i in indices])


@dataclasses.dataclass(frozen=True)
class SpeedSteering:
    """Choose, of `candidates` forecasts per segment, the one nearest `speed_m_s`.
    candidates 1 plays the CVAE's single draw (no steering)."""

    speed_m_s: float
    candidates: int = DEFAULT_CANDIDATES

    def __post_init__(self):
        if not (np.isfinite(self.speed_m_s) and self.speed_m_s >= 0):
            raise ValueError(f"steering speed must be a finite number >= 0 m/s, got {self.speed_m_s!r}")
        if int(self.candidates) != self.candidates or self.candidates < 1:
            raise ValueError(f"steering candidates must be a whole number >= 1, got {self.candidates!r}")

    @classmethod
    def toward_data(cls, problem, candidates=DEFAULT_CANDIDATES):
        """Toward the median of the training clips' mean speeds (the bundled set: its walks,
        32 of 41 clips, so a walking pace)."""
        return cls(float(np.median(clip_speeds(problem.clips, problem.train))), candidates)

    def pick(self, feats, layout):
        """feats (K, B, f, D) -> (B,) index of the forecast to play for each character."""
        return np.abs(forecast_speeds(feats, layout) - self.speed_m_s).argmin(axis=0)
