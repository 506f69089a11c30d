"""Extend a short cyclic clip (a run of one or two strides) by repeating its best cycle.

The CVAE learns from windows of past + future frames (90 at 30 Hz), and a clip shorter than
that gives none: the CMU locomotion set's runs (35_17-26) are 33-42 frames, so a synthesizer
trained on it had never seen a run forecast and could not run. A run or a walk is cyclic:
after one stride (two steps) the body is back in the pose it left, moved along its path.

    looped, seam = loop_clip(qpos, fps, min_frames=120)
    seam   # Seam(start=10, stop=33, error=0.56, ratio=0.38): frames 11..33 repeat; None: not cyclic

The seam is the pair of frames (i, j), at least `min_period_s` apart, whose pose features
(core.kinematic.poses: height, tilt, root velocity and yaw rate in the heading frame, hinge
angles; three frames around each, so velocities match too) are nearest, measured in units of
the clip's own spread of each feature. The clip is kept up to frame j; then frames i+1..j
repeat, each repetition with the seam's difference ramped out (frame i+m gets (1 - m/P) of
feats[j] - feats[i], P = j - i), so every repetition starts where the last one ended. Being
features, the repetitions carry on the clip's path and turning; world positions and headings
are integrated back with core.kinematic.poses.to_qpos.
"""
import dataclasses

import numpy as np

from .poses import features, root_start, to_qpos

MIN_PERIOD_S = 0.5
"""Shortest cycle looked for: a run's stride (two steps) takes 0.6-0.8 s, a walk's 1-1.2 s;
half a stride (one step) is the mirror pose, which the hinge angles tell apart."""

MAX_SEAM_RATIO = 0.6
"""Largest accepted seam error as a share of the farthest the pose gets from frame i within
the cycle (the same three-frame measure): a cyclic motion goes away and comes back, a motion
that drifts only gets farther. The CMU locomotion walks' best seams are at 0.20-0.35 of it,
its runs' at 0.27-0.47 (one or two strides); clips whose every feature drifts at 0.8-1.0.
The largest feature step across any CMU seam, once ramped out, is 2.5-7.6 times its clip's
mean step, within the 5-17 times of the clips' own largest steps."""


@dataclasses.dataclass(frozen=True)
class Seam:
    start: int
    """Frame i: the cycle repeated is frames i+1..stop."""
    stop: int
    """Frame j: the last original frame kept; its pose matches frame i's."""
    error: float
    """RMS feature difference across the seam, in the clip's stds."""
    ratio: float
    """`error` as a share of the farthest the pose gets from frame i before j (MAX_SEAM_RATIO)."""

    def to_dict(self):
        return dataclasses.asdict(self)


def find_seam(feats, fps, min_period_s=MIN_PERIOD_S):
    """The best seam (Seam) of features (F, D), or None when the clip is shorter than the
    shortest cycle and the three frames of a match. Frames 1..F-2 are candidates."""
    f = np.asarray(feats, float)
    n = f.shape[0]
    period = int(np.ceil(min_period_s * fps))
    if n < period + 3:
        return None
    z = (f - f.mean(axis=0)) / np.maximum(f.std(axis=0), 1e-3)
    ctx = np.concatenate([z[:-2], z[1:-1], z[2:]], axis=1)  # (n-2, 3D): frames k-1, k, k+1 for k = 1..n-2
    sq = (ctx ** 2).sum(axis=1)
    rms = np.sqrt(np.maximum(sq[:, None] + sq[None, :] - 2.0 * ctx @ ctx.T, 0.0) / ctx.shape[1])  # (n-2, n-2)
    i, j = np.meshgrid(np.arange(n - 2), np.arange(n - 2), indexing="ij")
    candidates = np.where(j - i >= period, rms, np.inf)
    a, b = np.unravel_index(np.argmin(candidates), candidates.shape)
    if not np.isfinite(candidates[a, b]):
        return None
    farthest = float(rms[a, a:b + 1].max())  # how far the pose goes from frame i within the cycle
    error = float(rms[a, b])
    return Seam(start=int(a) + 1, stop=int(b) + 1, error=error, ratio=error / max(farthest, 1e-9))


def loop_clip(qpos, fps, min_frames, min_period_s=MIN_PERIOD_S, max_ratio=MAX_SEAM_RATIO):
    """(qpos (max(F, min_frames), nq), Seam) of a clip qpos (F, nq) at `fps` Hz, extended by
    repeating its best cycle until it has `min_frames` frames; (qpos unchanged, None) when it
    already has them, and (qpos unchanged, None) too when it is not cyclic (no seam within
    `max_ratio`). Frames 0..seam.stop are the clip's own, unchanged."""
    q = np.asarray(qpos, float)
    if q.shape[0] >= min_frames:
        return q, None
    feats = features(q, fps)
    seam = find_seam(feats, fps, min_period_s)
    if seam is None or seam.ratio > max_ratio:
        return q, None
    i, j = seam.start, seam.stop
    period = j - i
    ramp = (1.0 - np.arange(1, period + 1) / period)[:, None]  # (P, 1): 1 - m/P for m = 1..P
    cycle = feats[i + 1:j + 1] + ramp * (feats[j] - feats[i])  # (P, D): ends exactly at feats[j]
    reps = int(np.ceil((min_frames - (j + 1)) / period))
    tail = to_qpos(np.tile(cycle, (reps, 1)), fps, *root_start(q[j]))
    if np.dot(tail[0, 3:7], q[j, 3:7]) < 0:  # keep the root quaternion's sign continuous
        tail[:, 3:7] *= -1.0
    return np.concatenate([q[:j + 1], tail])[:min_frames], seam
