"""Acclaim motion (AMC) parser: frames of per-bone values for a given ASF skeleton."""
import numpy as np

from ..errors import MocapFormatError
from .clip import Motion
from .tokens import parse_float, read_text

CMU_FPS = 120.0


def parse_amc(path, asf, fps=CMU_FPS):
    """Parse an AMC file against an AsfSkeleton -> Motion (file units and axes).

    Angles are degrees when the file says :DEGREES, radians when it says :RADIANS, and the
    ASF's angle unit otherwise. Every frame must give the same bones as the first frame;
    bones that no frame mentions keep a zero rotation.
    """
    skel = asf.skeleton
    text = read_text(path)
    unit = asf.angle_unit
    frames, current = [], None
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith(":"):
            word = line.split()[0].upper()
            if word == ":DEGREES":
                unit = "deg"
            elif word == ":RADIANS":
                unit = "rad"
            continue
        words = line.split()
        if len(words) == 1 and words[0].isdigit():
            current = {"number": int(words[0]), "line": n, "bones": {}}
            frames.append(current)
            continue
        if current is None:
            raise MocapFormatError(path, f"bone values before the first frame number: {line[:40]!r}", n)
        name, vals = words[0], words[1:]
        if name not in asf.amc_columns:
            raise MocapFormatError(path, f"bone {name!r} is not in the skeleton {asf.path}", n)
        if name in current["bones"]:
            raise MocapFormatError(path, f"bone {name!r} appears twice in frame {current['number']}", n)
        expected = len(asf.amc_columns[name])
        if len(vals) != expected:
            raise MocapFormatError(path, f"bone {name!r} has {len(vals)} values, the skeleton gives it {expected}", n)
        current["bones"][name] = [parse_float(path, n, v, f"{name} value") for v in vals]
    if not frames:
        raise MocapFormatError(path, "no frames: the file has no motion")
    _check_frames(path, frames, text)
    return _to_motion(asf, frames, unit), fps


def _check_frames(path, frames, text):
    expected = set(frames[0]["bones"])
    if not expected:
        raise MocapFormatError(path, f"frame {frames[0]['number']} has no bone values", frames[0]["line"])
    for k, f in enumerate(frames):
        missing = expected - set(f["bones"])
        extra = set(f["bones"]) - expected
        if missing:
            last = k == len(frames) - 1
            why = "the file ends inside this frame" if last else "this frame lacks bones the first frame has"
            raise MocapFormatError(path, f"frame {f['number']}: {why} ({', '.join(sorted(missing))})", f["line"])
        if extra:
            raise MocapFormatError(path, f"frame {f['number']} has bones the first frame lacks ({', '.join(sorted(extra))})", f["line"])


def _to_motion(asf, frames, unit):
    skel = asf.skeleton
    nf = len(frames)
    to_rad = np.pi / 180.0 if unit == "deg" else 1.0
    angles = np.zeros((nf, skel.ndof))
    translations = np.broadcast_to(np.array([j.offset for j in skel.joints]), (nf, len(skel.joints), 3)).copy()
    for name in frames[0]["bones"]:
        j = skel.index[name]
        values = np.array([f["bones"][name] for f in frames])
        for col, (kind, k) in enumerate(asf.amc_columns[name]):
            if kind == "t":
                translations[:, j, k] = values[:, col]
            else:
                angles[:, skel.dof_slices[j].start + k] = values[:, col] * to_rad
    return Motion(angles=np.unwrap(angles, axis=0), translations=translations)
