"""Clips of one skeleton -> pose features, a clip-disjoint train/test split, and windows.

    data = load_clips(paths, asf=None, fps=30)       # ClipData: names, qpos, feats, humanoid
    data = clipset_data(load_clipset(p), p)           # the same from a packed core.mocap.clipset
    train, test = split_clips(names, DataConfig())   # deterministic, by clip, per motion kind
    windows = Windows.from_clips(data, train_idx, past=30, future=60, stride=1)
    batch = windows.gather(idx)                       # (n, past + future, D) features
    norm = Normalizer.fit(data.feats[i] for i in train_idx)

One humanoid is built from the first clip and reused for every clip; every other clip's
skeleton must have the same joint names and offsets within `OFFSET_TOL_M` (else DatasetError).
Clips shorter than past + future frames give no window (`Windows.skipped` lists them), unless
they loop (DataConfig.loop_short_clips, core.kinematic.loops).
Heights are the clip's own (core.reference.clip_qpos, no floor lift): one dataset, one floor.
"""
import dataclasses
import glob
import os
import re

import mujoco
import numpy as np

from ..config_util import ConfigError
from ..humanoid import fit_limits_to_qpos
from ..humanoid.config import HumanoidConfig
from .loops import loop_clip
from .poses import PoseLayout, features

OFFSET_TOL_M = 1e-3


class DatasetError(ConfigError):
    """Clips that cannot form one dataset (no files, skeletons that differ, too short)."""


@dataclasses.dataclass
class DataConfig:
    """Which clips, how they are split and cut into windows."""

    clips: tuple = ()
    """Motion files (.bvh, .amc, exported .npz) of one skeleton: absolute paths, or paths
    relative to the job folder (a model and its clips that move together, models/)."""
    asf: str | None = None
    """ASF skeleton for .amc clips (None: found beside each AMC)."""
    fps: float = 30.0
    """Rate the clips are resampled to (the policy's), Hz."""
    past: int = 30
    """p: frames the forecaster sees (1 s at 30 Hz)."""
    future: int = 60
    """f: frames it forecasts (2 s at 30 Hz)."""
    test_fraction: float = 0.2
    """Share of the clips of each motion kind held out for testing (by clip, never by frame)."""
    split_seed: int = 0
    """Seed of the split (the split depends only on clip names, this seed and test_fraction)."""
    test_clips: tuple = ()
    """Explicit held-out clip names (file names without folder); overrides test_fraction."""
    stride: int = 1
    """Frames between the starts of consecutive training windows."""
    repair: bool = True
    """Blend over mocap glitches (joints turning faster than a body can; core.mocap.repair,
    default settings) before training, as the imitation jobs do."""
    align_hinges: bool = True
    """Put every clip's hinge angles on the whole turn of the humanoid's range and widen the
    ranges to hold all clips (align_to_humanoid). Models trained before this (no such key)
    load their clips without it, as they saw them."""
    loop_short_clips: bool = False
    """A training clip shorter than past + future (it gives no window) is extended by
    repeating its best cycle (core.kinematic.loops) to past + future + 1 s, so it gives one
    second's worth of windows: a run of one or two strides becomes something the model can
    forecast. A clip that is not cyclic stays skipped. Only training windows loop; held-out
    clips, episode starts and synthesis use the clips as they are. New `train-kinematic` jobs
    (and so the add-on's synthesizers) turn it on; off here so that a job saved before it
    resumes as it was made."""
    mirror: bool = False
    """Also train on every training clip's left-right mirror image (core.kinematic.mirror):
    a model with no side to prefer, on twice the windows. Needs a humanoid whose bodies name
    their sides (lFoot / rFoot, LeftFoot, Foot_L...) and are symmetric at rest. Held-out
    clips, episode starts and synthesis use the clips as they are."""


def expand_clips(patterns):
    """Files from a list of paths and glob patterns, absolute, sorted, duplicates removed."""
    out = set()
    for pat in patterns:
        hits = glob.glob(os.path.expanduser(pat))
        if not hits and os.path.exists(pat):
            hits = [pat]
        if not hits:
            raise DatasetError(f"{pat}: no such file (or no file matches the pattern)")
        out.update(os.path.abspath(h) for h in hits if os.path.isfile(h))
    if not out:
        raise DatasetError(f"no clip files in {list(patterns)}")
    return tuple(sorted(out))


def job_relative(paths, job_dir):
    """`paths` with the relative ones taken from `job_dir` (a job's config may name its clips
    relative to its own folder, so a shipped model and its clips move together; absolute
    paths are kept)."""
    return [p if os.path.isabs(p) else os.path.normpath(os.path.join(job_dir, p)) for p in paths]


def skeleton_signature(skel):
    """{'names': [...], 'offsets': [[x, y, z], ...]} of a core.mocap Skeleton (JSON-able)."""
    return {"names": list(skel.names), "offsets": [[float(v) for v in j.offset] for j in skel.joints]}


def check_signature(sig, ref, where):
    """DatasetError unless skeleton signature `sig` matches `ref` (names, offsets within tolerance)."""
    if sig["names"] != ref["names"]:
        raise DatasetError(f"{where}: its skeleton has other joints than the dataset's "
                           f"({len(sig['names'])} vs {len(ref['names'])} joints); one skeleton per dataset")
    diff = np.abs(np.asarray(sig["offsets"]) - np.asarray(ref["offsets"])).max(initial=0.0)
    if diff > OFFSET_TOL_M:
        raise DatasetError(f"{where}: its bone offsets differ from the dataset's by up to {diff * 1000:.1f} mm "
                           f"(tolerance {OFFSET_TOL_M * 1000:.0f} mm); one skeleton per dataset")


@dataclasses.dataclass
class ClipData:
    """The clips of a dataset at `fps`, in the humanoid's coordinates."""

    paths: list
    names: list
    """File names (no folder), the keys of the split."""
    qpos: list
    """Per clip (F_i, nq) qpos."""
    feats: list
    """Per clip (F_i, D) features (core.kinematic.poses)."""
    humanoid: object
    signature: dict
    fps: float
    repairs: dict = dataclasses.field(default_factory=dict)
    """{clip name: [core.mocap.repair.Repair]} of the clips that had glitches."""
    source: object = None
    """The core.mocap Clip the humanoid was built from (the first clip, repaired, at its own
    rate), or None when the humanoid was given: what core.mocap.clipset stores to rebuild it."""

    @property
    def layout(self):
        return PoseLayout.for_nq(self.qpos[0].shape[1])


def align_to_humanoid(qpos_list, humanoid, margin_rad):
    """Clips converted one by one to one humanoid, made consistent with it (in place).

    Each clip's conversion centres a hinge's trajectory on [-pi, pi] by whole turns, so a
    hinge that sits near +-pi (Bandai's UpperLeg_R_Zrotation) lands at +3.1 in one clip and
    -3.1 in the next: the same pose, but 2 pi outside the joint range built from the first
    clip, which the constraint solver then yanks back (the left-turn clips launched the
    control policy off the ground within 5 steps), and a forecaster sees two angles for one
    pose. Here every clip's hinge moves by the whole turns that bring its mean nearest the
    middle of the humanoid's range; then the ranges widen to hold all clips (`margin_rad`
    to spare), as core.humanoid.build does for its own clip. qpos_list: [(F_i, nq)]."""
    model = humanoid.model
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    adr = model.jnt_qposadr[hinges]
    middle = model.jnt_range[hinges].mean(axis=1)
    for q in qpos_list:
        turns = np.round((middle - q[:, adr].mean(axis=0)) / (2 * np.pi))
        q[:, adr] += 2 * np.pi * turns
    fit_limits_to_qpos(humanoid, qpos_list, margin_rad)


def load_clips(paths, asf=None, fps=30.0, humanoid=None, signature=None, repair=True, align=True):
    """Read and convert clips; build the humanoid from the first unless one is given.

    `signature` (from a trained model) is the skeleton every clip must match; `repair`:
    blend over each clip's glitches first (core.mocap.repair), listed in ClipData.repairs;
    `align`: align_to_humanoid (which may widen the humanoid's joint ranges).
    """
    from ..humanoid import build
    from ..mocap import load
    from ..mocap.repair import RepairConfig, repair_glitches
    from ..reference import clip_qpos

    if not paths:
        raise DatasetError("no clips given")
    out_q, names, repairs, source = [], [], {}, None
    for path in paths:
        clip = load(path, asf=asf) if str(path).lower().endswith(".amc") else load(path)
        if repair:
            clip, fixed = repair_glitches(clip, RepairConfig())
            if fixed:
                repairs[os.path.basename(path)] = fixed
        sig = skeleton_signature(clip.skeleton)
        if signature is None:
            signature = sig
        check_signature(sig, signature, path)
        if humanoid is None:
            humanoid, source = build(clip), clip
        clip = clip.resample(fps) if abs(clip.fps - fps) > 1e-9 else clip
        if clip.frames < 2:
            raise DatasetError(f"{path}: {clip.frames} frame(s) is too short")
        out_q.append(clip_qpos(clip, humanoid))
        names.append(os.path.basename(path))
    if len(set(names)) != len(names):
        raise DatasetError("two clips have the same file name; the split is by file name")
    if align:
        align_to_humanoid(out_q, humanoid, np.deg2rad(HumanoidConfig().limit_margin_deg))
    out_f = [features(q, fps).astype(np.float32) for q in out_q]
    return ClipData(list(paths), names, out_q, out_f, humanoid, signature, float(fps), repairs, source)


def clipset_data(cs, path, names=None):
    """ClipData of a core.mocap.clipset ClipSet read from `path` (its clips `names`, default
    all, in the set's order), as load_clips gave them: the humanoid built from the set's
    source clip and, when the set was aligned, its joint ranges widened to hold these clips
    (load_clips with a humanoid given widens over the clips it loads, no more)."""
    from ..humanoid import build

    index = {n: i for i, n in enumerate(cs.names)}
    missing = [n for n in (names or ()) if n not in index]
    if missing:
        raise DatasetError(f"{path}: has no clip {', '.join(missing)}")
    picked = [index[n] for n in names] if names is not None else list(range(len(cs.names)))
    qpos = [cs.qpos[i].copy() for i in picked]
    humanoid = build(cs.clip)
    if cs.align:  # the stored hinges are already on the humanoid's turns: only the ranges widen
        fit_limits_to_qpos(humanoid, qpos, np.deg2rad(HumanoidConfig().limit_margin_deg))
    feats = [features(q, cs.fps).astype(np.float32) for q in qpos]
    return ClipData([os.path.join(str(path), cs.names[i]) for i in picked], [cs.names[i] for i in picked], qpos,
                    feats, humanoid, skeleton_signature(cs.clip.skeleton), cs.fps, source=cs.clip)


def dataset_humanoid(data, signature=None, job_dir="."):
    """The humanoid a trained model's clips were converted to, before its ranges widened:
    built from the first of its clips (`data`: the job's data section as a dict, its relative
    paths from `job_dir`), so that other clips align to the same whole turns (align_to_humanoid)."""
    first = expand_clips(job_relative(data["clips"], job_dir))[0]
    return load_clips([first], data.get("asf"), data.get("fps", 30.0), signature=signature,
                      repair=data.get("repair", False), align=False).humanoid


def motion_kind(name):
    """'dataset-2_run_normal_012.bvh' -> 'dataset-2_run_normal' (trailing number and extension dropped)."""
    stem = os.path.splitext(name)[0]
    return re.sub(r"[_\-. ]*\d+$", "", stem) or stem


def split_clips(names, cfg):
    """(train, test): sorted lists of indices into `names`, disjoint, deterministic.

    With cfg.test_clips: exactly those are held out. Otherwise per motion kind
    (`motion_kind`) round(test_fraction * n) clips (at least one when a kind has >= 2 clips)
    are drawn with numpy's default_rng(split_seed) from the kind's sorted names.
    """
    names = list(names)
    if cfg.test_clips:
        missing = sorted(set(cfg.test_clips) - set(names))
        if missing:
            raise DatasetError(f"test_clips not among the clips: {', '.join(missing)}")
        test = {i for i, n in enumerate(names) if n in set(cfg.test_clips)}
    else:
        rng = np.random.default_rng(cfg.split_seed)
        kinds = {}
        for i, n in enumerate(names):
            kinds.setdefault(motion_kind(n), []).append(i)
        test = set()
        for kind in sorted(kinds):
            idx = sorted(kinds[kind], key=lambda i: names[i])
            k = int(round(cfg.test_fraction * len(idx)))
            if cfg.test_fraction > 0 and len(idx) >= 2:
                k = max(k, 1)
            k = min(k, len(idx) - 1) if len(names) > 1 else 0
            test.update(idx[j] for j in rng.permutation(len(idx))[:k])
    train = sorted(set(range(len(names))) - test)
    return train, sorted(test)


@dataclasses.dataclass
class Windows:
    """All (past + future)-frame windows of some clips, gathered on demand (no copies).

    frames (N_frames, D) float32: the clips' features back to back; starts (N,) index of a
    window's first frame in `frames`; clip (N,) index of its clip (in ClipData order);
    offset (N,) its first frame within that clip (a mirrored window, `mirrored` (N,), has
    the clip's index and offset of the window it is the mirror image of).
    """

    frames: np.ndarray
    starts: np.ndarray
    clip: np.ndarray
    offset: np.ndarray
    length: int
    skipped: list
    looped: dict = dataclasses.field(default_factory=dict)
    """{clip name: core.kinematic.loops.Seam} of the short clips extended by their cycle."""
    mirrored: np.ndarray = None
    """(N,) bool: the window is a clip's mirror image (None: no mirrored window)."""

    @classmethod
    def from_clips(cls, data, clip_indices, past, future, stride=1, loop_short=False, mirror=None):
        """loop_short: extend a clip shorter than past + future by its cycle (DataConfig.loop_short_clips);
        mirror: a core.kinematic.mirror.Mirror, to add each clip's mirror image (DataConfig.mirror)."""
        length = past + future
        chunks, starts, clips, offsets, skipped, looped, base = [], [], [], [], [], {}, 0
        flipped = []
        for i in clip_indices:
            f = data.feats[i]
            if loop_short and f.shape[0] < length:
                q, seam = loop_clip(data.qpos[i], data.fps, length + int(round(data.fps)))
                if seam is not None:
                    f, looped[data.names[i]] = features(q, data.fps).astype(np.float32), seam
            n = f.shape[0] - length + 1
            if n <= 0:
                skipped.append(data.names[i])
                continue
            off = np.arange(0, n, stride)
            for image in (f,) if mirror is None else (f, mirror(f).astype(np.float32)):
                chunks.append(image)
                starts.append(base + off)
                offsets.append(off)
                clips.append(np.full(len(off), i))
                flipped.append(np.full(len(off), image is not f))
                base += f.shape[0]
        if not chunks:
            raise DatasetError(f"no clip is long enough for a {length}-frame window ({past} past + {future} future)")
        return cls(np.concatenate(chunks), np.concatenate(starts), np.concatenate(clips),
                   np.concatenate(offsets), length, skipped, looped,
                   None if mirror is None else np.concatenate(flipped))

    def __len__(self):
        return len(self.starts)

    def gather(self, idx):
        """(len(idx), length, D) features of windows idx."""
        return self.frames[self.starts[np.asarray(idx)][:, None] + np.arange(self.length)]


STILL_STD = 0.01
"""A feature whose std over the training frames is below this (0.6 degrees of a hinge angle)
is still in the data, and is encoded as its mean (0) whatever the input. The CMU takes hold
12 hinges (4 three-axis joints) exactly still; the simulated humanoid moves them a few
hundredths of a radian, which the data's ~0 std turned into 20-35 std inputs, so every
forecast made from a simulated past (all but an episode's first) was off: in synthesis its
path turned more than 45 degrees from the walker's in 64 % of them (0 % from data pasts)."""


@dataclasses.dataclass
class Normalizer:
    """Per-feature mean and std (D,) of the training frames; std floored at `floor`; features
    still in the data (std < STILL_STD) encode to 0."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, feats, floor=1e-3):
        x = np.concatenate(list(feats)).astype(np.float64)
        return cls(x.mean(axis=0).astype(np.float32), np.maximum(x.std(axis=0), floor).astype(np.float32))

    def encode(self, x):
        z = (x - self.mean) / self.std
        z[..., self.std < STILL_STD] = 0.0
        return z

    def decode(self, x):
        return x * self.std + self.mean

    def state_dict(self):
        import torch
        return {"mean": torch.from_numpy(self.mean.copy()), "std": torch.from_numpy(self.std.copy())}

    @classmethod
    def from_state_dict(cls, d):
        return cls(np.asarray(d["mean"], np.float32), np.asarray(d["std"], np.float32))
