"""A set of clips as humanoid poses in one `.npz`: what a shipped synthesizer carries instead
of the mocap files it learned from (models/*/clips.npz, written by `python -m core pack-clips`).

    save_clipset(ClipSet(names, qpos, fps, repair, align, clip, note), "clips.npz")
    cs = load_clipset("clips.npz")       # MocapFormatError naming the file and the problem

Keys (plain arrays, loaded with allow_pickle=False; numpy only, so Blender's own Python
reads it for the rig):
    format "rfc-clipset", version 1
    names (N,) str          the clips' file names (the keys of a model's clip-disjoint split)
    frames (N,) int         frames of each clip at `fps`
    qpos (sum frames, nq)   the clips' qpos back to back, float64: as core.kinematic.dataset.
                            load_clips made them (glitches repaired if `repair`, hinges put on
                            the humanoid's whole turns if `align`), metres and radians
    fps, repair, align      how they were made (checked against the model that reads them)
    note                    what they came from and the command that wrote them
    clip.*                  the first clip as load_clips built the humanoid from it (repaired,
                            at its own rate): core.mocap.clipfile's keys under the prefix
                            `clip.`; the humanoid and the rig's skeleton are built from it.
"""
import dataclasses
import zipfile
import zlib

import numpy as np

from ..atomic import atomic_write
from ..errors import MocapFormatError
from .clipfile import clip_arrays, clip_from_arrays

FILE_NAME = "clips.npz"
"""A synthesizer folder's packed clips, beside its kinematic/ job (core.kinematic.model_data)."""
FORMAT = "rfc-clipset"
VERSION = 1
CLIP_PREFIX = "clip."
_REQUIRED = ("format", "version", "names", "frames", "qpos", "fps", "repair", "align")


@dataclasses.dataclass
class ClipSet:
    names: list
    """Clip file names, unique."""
    qpos: list
    """Per clip (F_i, nq) qpos at `fps`, float64."""
    fps: float
    repair: bool
    align: bool
    clip: object
    """The core.mocap Clip the humanoid is built from (the first clip, at its own rate)."""
    note: str = ""


def save_clipset(cs, path):
    """Write `cs` to `path` atomically (compressed .npz; a temp file renamed over it)."""
    arrays = dict(format=np.array(FORMAT), version=np.array(VERSION),
                  names=np.array([str(n) for n in cs.names], dtype=str),
                  frames=np.array([q.shape[0] for q in cs.qpos], dtype=np.int64),
                  qpos=np.concatenate([np.asarray(q, np.float64) for q in cs.qpos]),
                  fps=np.array(float(cs.fps)), repair=np.array(bool(cs.repair)), align=np.array(bool(cs.align)),
                  note=np.array(str(cs.note)))
    arrays.update({CLIP_PREFIX + k: v for k, v in clip_arrays(cs.clip).items()})
    atomic_write(path, lambda f: np.savez_compressed(f, **arrays))
    return path


def load_clipset(path):
    """The ClipSet of `path`; one MocapFormatError naming the file and the problem when it
    is truncated, not a clip set, has missing keys, or values that do not fit (NaN, lengths)."""
    path = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise MocapFormatError(path, "no such file") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, zlib.error) as e:
        raise MocapFormatError(path, f"not a readable .npz clip set ({e})") from None
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise MocapFormatError(path, f"not an RFC clip set: missing {', '.join(missing)}")
    if data["format"].ndim or str(data["format"]) != FORMAT or int(data["version"]) > VERSION:
        raise MocapFormatError(path, f"unsupported clip set format {str(data['format'])!r} version {int(data['version'])}")
    names, frames, qpos = data["names"], data["frames"], data["qpos"]
    checks = [
        (names.ndim == 1 and len(names) >= 1 and frames.shape == names.shape, "names and frames must be (N,), N >= 1"),
        (len(set(names.tolist())) == len(names), "two clips have the same name"),
        (qpos.ndim == 2 and qpos.shape[1] >= 7, "qpos must be (frames, nq) with nq >= 7"),
        (frames.dtype.kind in "iu" and (frames >= 2).all() and int(frames.sum()) == qpos.shape[0],
         f"frames must be >= 2 each and sum to qpos' {qpos.shape[0]} rows"),
        (qpos.dtype.kind == "f" and np.isfinite(qpos).all(), "non-finite qpos values"),
        (np.isfinite(data["fps"]) and float(data["fps"]) > 0, "fps must be positive"),
    ]
    for ok, problem in checks:
        if not ok:
            raise MocapFormatError(path, problem)
    clip = clip_from_arrays({k[len(CLIP_PREFIX):]: v for k, v in data.items() if k.startswith(CLIP_PREFIX)},
                            path, what="clip set's source clip (clip.*)")
    ends = np.cumsum(frames)
    return ClipSet([str(n) for n in names], np.split(qpos.astype(np.float64), ends[:-1]), float(data["fps"]),
                   bool(data["repair"]), bool(data["align"]), clip, str(data["note"]) if "note" in data else "")
