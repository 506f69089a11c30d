"""BVH (Biovision hierarchy) parser: any hierarchy, any Euler orders, 3/6-channel joints.

Returns the skeleton and motion in the file's own units and axes (see `convert.py` for
metres and z up). Rotation channels compose in the order listed (R = R_1 R_2 R_3);
translation channels replace the joint's OFFSET, as in Blender's importer.
"""
import re

import numpy as np

from ..errors import MocapFormatError
from .clip import Joint, Motion, Skeleton
from .tokens import parse_float, read_text, snap_fps

CHANNELS = {
    "xposition": ("t", 0), "yposition": ("t", 1), "zposition": ("t", 2),
    "xrotation": ("r", 0), "yrotation": ("r", 1), "zrotation": ("r", 2),
}
_TOKEN = re.compile(r"\{|\}|[^\s{}]+")


class _Tokens:
    """A cursor over (line, token) pairs of the hierarchy part of a file."""

    def __init__(self, path, text):
        self.path = path
        self.items = [(n, t) for n, line in enumerate(text.splitlines(), 1) for t in _TOKEN.findall(line)]
        self.pos = 0

    def line(self):
        if self.pos < len(self.items):
            return self.items[self.pos][0]
        return self.items[-1][0] if self.items else 1

    def peek(self):
        return self.items[self.pos][1] if self.pos < len(self.items) else None

    def next(self, what):
        if self.pos >= len(self.items):
            raise MocapFormatError(self.path, f"the file ends where {what} was expected", self.line())
        self.pos += 1
        return self.items[self.pos - 1][1]

    def expect(self, word):
        line, tok = self.line(), self.next(f"'{word}'")
        if tok.lower() != word.lower():
            raise MocapFormatError(self.path, f"expected '{word}', found {tok!r}", line)

    def floats(self, n, what):
        return [parse_float(self.path, self.line(), self.next(what), what) for _ in range(n)]


def _parse_joint(tok, joints, channels, parent, name, name_line):
    """Parse one joint block after its name; fills `joints` and `channels` (joint, kind, axis)."""
    path = tok.path
    tok.expect("{")
    tok.expect("OFFSET")
    offset = np.array(tok.floats(3, "OFFSET value"))
    index = len(joints)
    dof_axes, dof_names, has_t = [], [], False
    if (tok.peek() or "").lower() == "channels":
        tok.next("CHANNELS")
        line = tok.line()
        count_tok = tok.next("the channel count")
        if not count_tok.isdigit():
            raise MocapFormatError(path, f"CHANNELS count {count_tok!r} is not a whole number", line)
        count = int(count_tok)
        for _ in range(count):
            cline, cname = tok.line(), tok.next("a channel name")
            kind = CHANNELS.get(cname.lower())
            if kind is None:
                if cname.lower() in ("joint", "end", "}", "{", "offset", "channels"):
                    raise MocapFormatError(path, f"CHANNELS {count} of joint {name!r} lists fewer than {count} channel names", line)
                raise MocapFormatError(path, f"unknown channel name {cname!r} in joint {name!r}", cline)
            channels.append((index, kind[0], kind[1]))
            if kind[0] == "r":
                axis = np.zeros(3)
                axis[kind[1]] = 1.0
                dof_axes.append(axis)
                dof_names.append(cname)
            else:
                has_t = True
        nxt = (tok.peek() or "").lower()
        if CHANNELS.get(nxt):
            raise MocapFormatError(path, f"CHANNELS {count} of joint {name!r} lists more than {count} channel names", line)
    joint = Joint(name=name, parent=parent, offset=offset, dof_axes=np.array(dof_axes).reshape(-1, 3),
                  dof_names=tuple(dof_names), has_translation=has_t)
    joints.append(joint)
    while True:
        line, word = tok.line(), tok.next("'}' closing joint " + repr(name))
        low = word.lower()
        if low == "}":
            return
        if low == "joint":
            child_line = tok.line()
            _parse_joint(tok, joints, channels, index, _read_name(tok), child_line)
        elif low == "end":
            tok.expect("Site")
            tok.expect("{")
            tok.expect("OFFSET")
            joint.end_sites.append(np.array(tok.floats(3, "End Site OFFSET value")))
            tok.expect("}")
        else:
            raise MocapFormatError(path, f"unexpected {word!r} inside joint {name!r}", line)


def _read_name(tok):
    """A joint name: the tokens up to '{' (names may contain spaces or colons)."""
    parts = []
    while tok.peek() not in (None, "{"):
        parts.append(tok.next("a joint name"))
    if not parts:
        raise MocapFormatError(tok.path, "a joint has no name", tok.line())
    return " ".join(parts)


def _split_motion(path, text):
    """(hierarchy text, motion lines with their numbers); a file without MOTION is an error."""
    lines = text.splitlines()
    for n, line in enumerate(lines):
        if line.strip().lower() == "motion":
            return "\n".join(lines[:n]), n + 1, lines[n + 1:]
    return text, None, []


def _header_value(path, lines, start, key):
    """Value of 'Frames:' / 'Frame Time:' at the first non-blank line; returns (value, next index)."""
    i = 0
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines):
        raise MocapFormatError(path, f"the MOTION section ends before '{key}'", start + i)
    line = lines[i].strip()
    if not line.lower().replace(" ", "").startswith(key.lower().replace(" ", "")):
        raise MocapFormatError(path, f"expected '{key}', found {line[:40]!r}", start + i + 1)
    return line.split(":", 1)[1].strip() if ":" in line else "", i + 1


def parse_bvh(path):
    """Parse a BVH file -> (Skeleton in file units/axes, Motion, fps). Raises MocapFormatError."""
    text = read_text(path)
    hierarchy, motion_line, motion_lines = _split_motion(path, text)
    tok = _Tokens(path, hierarchy)
    tok.expect("HIERARCHY")
    tok.expect("ROOT")
    joints, channels = [], []
    root_line = tok.line()
    _parse_joint(tok, joints, channels, -1, _read_name(tok), root_line)
    if tok.peek() is not None:
        word = tok.peek()
        if word.lower() == "root":
            raise MocapFormatError(path, "more than one ROOT: only one skeleton per file is supported", tok.line())
        raise MocapFormatError(path, f"unexpected {word!r} after the skeleton", tok.line())
    if motion_line is None:
        raise MocapFormatError(path, "no MOTION section: the file has a skeleton but no animation")
    if not channels:
        raise MocapFormatError(path, "the skeleton has no channels: nothing moves")

    frames_txt, i = _header_value(path, motion_lines, motion_line + 1, "Frames:")
    frames_line = motion_line + i
    if not frames_txt.isdigit():
        raise MocapFormatError(path, f"'Frames:' {frames_txt!r} is not a whole number", frames_line)
    frames = int(frames_txt)
    if frames == 0:
        raise MocapFormatError(path, "Frames: 0, there is nothing to imitate", frames_line)
    ft_txt, j = _header_value(path, motion_lines[i:], motion_line + 1 + i, "Frame Time:")
    ft_line = motion_line + i + j
    frame_time = parse_float(path, ft_line, ft_txt, "Frame Time")
    if frame_time <= 0:
        raise MocapFormatError(path, f"Frame Time {ft_txt} must be positive", ft_line)
    data = _read_rows(path, motion_lines[i + j:], motion_line + 1 + i + j, frames, len(channels))
    return _to_motion(joints, channels, data, snap_fps(1.0 / frame_time))


def _read_rows(path, lines, first_line, frames, nchan):
    """(frames, nchan) floats from the data lines; names the line of any bad row."""
    rows = [(first_line + k, line.split()) for k, line in enumerate(lines) if line.strip()]
    if rows and all(len(r) == nchan for _, r in rows):
        if len(rows) < frames:
            raise MocapFormatError(path, f"Frames: {frames} declared but only {len(rows)} data rows", rows[-1][0])
        rows = rows[:frames]  # extra rows beyond the declared count are ignored, as other readers do
    else:
        # Values wrapped over lines (or all on one line): read them as one token stream,
        # but only when the count works out to whole frames; else report the first bad row.
        flat = [(n, t) for n, r in rows for t in r]
        if len(flat) < frames * nchan or (len(flat) - frames * nchan) % nchan:
            for n, r in rows:
                if len(r) != nchan:
                    last = n == rows[-1][0]
                    what = "the file ends inside this data row" if last and len(r) < nchan else "data row"
                    raise MocapFormatError(path, f"{what}: {len(r)} values, expected {nchan} (one per channel)", n)
            raise MocapFormatError(path, f"Frames: {frames} declared but only {len(flat) // nchan} data rows", rows[-1][0] if rows else first_line)
        rows = [(flat[k * nchan][0], [t for _, t in flat[k * nchan:(k + 1) * nchan]]) for k in range(frames)]
    try:
        data = np.array([r for _, r in rows], dtype=float)
    except ValueError:
        for n, r in rows:
            for t in r:
                parse_float(path, n, t)
        raise
    bad = ~np.isfinite(data)
    if bad.any():
        k, c = np.argwhere(bad)[0]
        raise MocapFormatError(path, f"value {rows[k][1][c]!r} is not a finite number (channel {c + 1})", rows[k][0])
    return data


def _to_motion(joints, channels, data, fps):
    """Split the channel columns into per-joint angles (radians) and translations."""
    skeleton = Skeleton(joints)
    frames = data.shape[0]
    angles = np.zeros((frames, skeleton.ndof))
    translations = np.broadcast_to(np.array([j.offset for j in joints]), (frames, len(joints), 3)).copy()
    next_dof = [s.start for s in skeleton.dof_slices]
    for col, (j, kind, axis) in enumerate(channels):
        if kind == "r":
            angles[:, next_dof[j]] = np.deg2rad(data[:, col])
            next_dof[j] += 1
        else:
            translations[:, j, axis] = data[:, col]
    return skeleton, Motion(angles=np.unwrap(angles, axis=0), translations=translations), fps
