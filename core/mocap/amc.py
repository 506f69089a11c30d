"""Acclaim motion (AMC) parser: frames of per-bone values for a given ASF skeleton."""
import numpy as np

from ..errors import MocapFormatError
from .clip import Motion
from .tokens import parse_float, read_text, shorten

CMU_FPS = 120.0


def parse_amc(path, asf, fps=CMU_FPS):
    """Parse an AMC file against an AsfSkeleton -> (Motion in file units and axes, fps).

    Angles are degrees when the file says :DEGREES, radians when it says :RADIANS, and the
    ASF's angle unit otherwise (CMU's say deg). Every frame must give the same bones as the
    first frame; bones that no frame mentions keep a zero rotation. The structure is checked
    line by line; the numbers are converted in bulk per bone (the first bad one in the file
    is then looked up to name its line).
    """
    text = read_text(path)
    unit = asf.angle_unit
    frames, current = [], None
    for n, raw in enumerate(text.splitlines(), 1):
        words = raw.split()
        if not words or words[0][0] == "#":
            continue
        head = words[0]
        if head[0] == ":":
            if head.upper() == ":DEGREES":
                unit = "deg"
            elif head.upper() == ":RADIANS":
                unit = "rad"
            continue
        if len(words) == 1 and head.isdigit():
            number = int(head)
            if current is not None and number != current["number"] + 1:
                # A gap or a repeat would silently shift the timing of everything after it.
                raise MocapFormatError(path, f"frame {number} follows frame {current['number']}: frames must count up by one", n)
            current = {"number": number, "line": n, "bones": {}}
            frames.append(current)
            continue
        if current is None:
            raise MocapFormatError(path, f"bone values before the first frame number: {shorten(raw.strip())!r}", n)
        columns = asf.amc_columns.get(head)
        if columns is None:
            raise MocapFormatError(path, f"bone {shorten(head)!r} is not in the skeleton {asf.path}", n)
        if head in current["bones"]:
            raise MocapFormatError(path, f"bone {head!r} appears twice in frame {current['number']}", n)
        if len(words) - 1 != len(columns):
            raise MocapFormatError(path, f"bone {head!r} has {len(words) - 1} values, the skeleton gives it {len(columns)}", n)
        current["bones"][head] = (n, words[1:])
    if not frames:
        raise MocapFormatError(path, "no frames: the file has no motion")
    _check_frames(path, frames)
    return _to_motion(path, asf, frames, unit), fps


def _check_frames(path, frames):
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
            raise MocapFormatError(path, f"frame {f['number']} has bones the first frame lacks ({', '.join(sorted(extra))})",
                                   f["bones"][min(extra)][0])


def _bone_values(name, frames):
    """(frames, values) floats of one bone, or None when one is not a finite number."""
    try:
        values = np.array([f["bones"][name][1] for f in frames], dtype=float)
    except ValueError:
        return None
    return values if np.isfinite(values).all() else None


def _raise_first_bad_value(path, frames):
    """Name the first value in the file (by line) that is not a finite number."""
    rows = sorted((n, name, vals) for f in frames for name, (n, vals) in f["bones"].items())
    for n, name, vals in rows:
        for t in vals:
            parse_float(path, n, t, f"{name} value")
    raise AssertionError("a bad value was seen but not found again")


def _to_motion(path, asf, frames, unit):
    skel = asf.skeleton
    nf = len(frames)
    to_rad = np.pi / 180.0 if unit == "deg" else 1.0
    angles = np.zeros((nf, skel.ndof))
    translations = np.broadcast_to(np.array([j.offset for j in skel.joints]), (nf, len(skel.joints), 3)).copy()
    for name in frames[0]["bones"]:
        j = skel.index[name]
        values = _bone_values(name, frames)
        if values is None:
            _raise_first_bad_value(path, frames)
        for col, (kind, k) in enumerate(asf.amc_columns[name]):
            if kind == "t":
                translations[:, j, k] = values[:, col]
            else:
                angles[:, skel.dof_slices[j].start + k] = values[:, col] * to_rad
    # Unwrapped along time, as for BVH: a 179 -> -179 degree step is 2 degrees.
    return Motion(angles=np.unwrap(angles, axis=0), translations=translations)
