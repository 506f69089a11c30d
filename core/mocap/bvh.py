"""BVH (Biovision hierarchy) parser: any hierarchy, any Euler orders, 3/6-channel joints.

Returns the skeleton and motion in the file's own units and axes (see `convert.py` for
metres and z up). Rotation channels compose in the order listed (R = R_1 R_2 R_3).
Position channels of the root give its position (they replace its OFFSET, as in Blender's
importer); position channels of other joints are read the way the file was written, see
`_relative_translations`.

The hierarchy and the MOTION header are read as a stream of tokens (keywords may be in any
case, split over lines or share a line); the data is read row by row, so a bad row is
reported with its line, or as one stream when the rows are wrapped or all on one line.
"""
import re

import numpy as np

from ..errors import MocapFormatError
from .clip import Joint, Motion, Skeleton
from .tokens import parse_float, read_text, snap_fps, shorten

CHANNELS = {
    "xposition": ("t", 0), "yposition": ("t", 1), "zposition": ("t", 2),
    "xrotation": ("r", 0), "yrotation": ("r", 1), "zrotation": ("r", 2),
}
KEYWORDS = ("joint", "end", "}", "{", "offset", "channels", "root", "motion")
_NOT_IN_NAMES = ("joint", "}", "offset", "channels", "root", "motion")
_TOKEN = re.compile(r"\{|\}|[^\s{}]+")


class _Tokens:
    """A cursor over the tokens of a file's lines, tokenized lazily (the data part never is)."""

    def __init__(self, path, lines):
        self.path, self.lines = path, lines
        self._scan = ((i, m.group(), m.end()) for i, line in enumerate(lines) for m in _TOKEN.finditer(line))
        self._ahead = next(self._scan, None)
        self._last = None

    def line(self):
        """1-based line of the next token (of the last one at the end of the file)."""
        if self._ahead is not None:
            return self._ahead[0] + 1
        return self._last[0] + 1 if self._last else max(len(self.lines), 1)

    def peek(self):
        return self._ahead[1] if self._ahead is not None else None

    def next(self, what):
        if self._ahead is None:
            raise MocapFormatError(self.path, f"the file ends where {what} was expected", self.line())
        self._last, self._ahead = self._ahead, next(self._scan, None)
        return self._last[1]

    def expect(self, word):
        line, tok = self.line(), self.next(f"'{word}'")
        if tok.lower() != word.lower():
            raise MocapFormatError(self.path, f"expected '{word}', found {shorten(tok)!r}", line)

    def floats(self, n, what):
        return [parse_float(self.path, self.line(), self.next(what), what) for _ in range(n)]

    def rest(self):
        """[(line number, text)] of everything after the last token read."""
        i, _, end = self._last
        return [(i + 1, self.lines[i][end:])] + [(k + 1, s) for k, s in enumerate(self.lines[i + 1:], i + 1)]


def _parse_channels(tok, name, index, channels):
    """Read 'CHANNELS n name...'; appends (joint, kind, axis) to `channels`; returns the rotation names."""
    path = tok.path
    tok.next("CHANNELS")
    line = tok.line()
    count_tok = tok.next("the channel count")
    if not count_tok.isdigit():
        raise MocapFormatError(path, f"CHANNELS count {shorten(count_tok)!r} of joint {name!r} is not a whole number", line)
    count = int(count_tok)
    rot_names, seen = [], set()
    for _ in range(count):
        cline = tok.line()
        cname = tok.next(f"{count} channel names for joint {name!r}")
        kind = CHANNELS.get(cname.lower())
        if kind is None:
            if cname.lower() in KEYWORDS:
                raise MocapFormatError(path, f"CHANNELS {count} of joint {name!r} lists fewer than {count} channel names", line)
            raise MocapFormatError(path, f"unknown channel name {shorten(cname)!r} in joint {name!r}", cline)
        if kind[0] == "t" and kind in seen:
            raise MocapFormatError(path, f"channel {cname!r} is listed twice in joint {name!r}", cline)
        seen.add(kind)
        channels.append((index, kind[0], kind[1]))
        if kind[0] == "r":
            rot_names.append(cname)
    if CHANNELS.get((tok.peek() or "").lower()):
        raise MocapFormatError(path, f"CHANNELS {count} of joint {name!r} lists more than {count} channel names", line)
    return rot_names


def _parse_joint(tok, joints, channels, parent, name):
    """Parse one joint block after its name; fills `joints` and `channels` (joint, kind, axis)."""
    path = tok.path
    tok.expect("{")
    tok.expect("OFFSET")
    offset = np.array(tok.floats(3, f"OFFSET value of joint {name!r}"))
    index = len(joints)
    rot_names = []
    if (tok.peek() or "").lower() == "channels":
        rot_names = _parse_channels(tok, name, index, channels)
    axes = np.zeros((len(rot_names), 3))
    for k, cname in enumerate(rot_names):
        axes[k, CHANNELS[cname.lower()][1]] = 1.0
    joint = Joint(name=name, parent=parent, offset=offset, dof_axes=axes, dof_names=tuple(rot_names),
                  has_translation=any(c[0] == index and c[1] == "t" for c in channels))
    joints.append(joint)
    while True:
        line, word = tok.line(), tok.next(f"'}}' closing joint {name!r}")
        low = word.lower()
        if low == "}":
            return
        if low == "joint":
            _parse_joint(tok, joints, channels, index, _read_name(tok))
        elif low == "end":
            tok.expect("Site")
            tok.expect("{")
            tok.expect("OFFSET")
            joint.end_sites.append(np.array(tok.floats(3, f"End Site OFFSET value of joint {name!r}")))
            tok.expect("}")
        elif low in ("channels", "offset"):
            raise MocapFormatError(path, f"joint {name!r} has a second {word} (or it is out of place)", line)
        else:
            raise MocapFormatError(path, f"unexpected {shorten(word)!r} inside joint {name!r}", line)


def _read_name(tok):
    """A joint name: the tokens up to '{' (names may contain spaces or colons)."""
    line, parts = tok.line(), []
    while tok.peek() not in (None, "{"):
        if parts and tok.peek().lower() in _NOT_IN_NAMES:
            break  # a missing '{': let _parse_joint report it at this token
        parts.append(tok.next("a joint name"))
    if not parts:
        raise MocapFormatError(tok.path, "a joint has no name", line)
    return " ".join(parts)


def _header_words(tok):
    """The words of the MOTION header, lazily, with ':' dropped ('Frames:30' -> 'Frames', '30')."""
    while True:
        line = tok.line()
        text = tok.next("the MOTION header ('Frames:' and 'Frame Time:')")
        for word in text.split(":"):
            if word:
                yield line, word


def _parse_header(tok):
    """After 'MOTION': (frames, frame time in seconds). The data starts after the last word read."""
    path = tok.path
    words = _header_words(tok)
    line, word = next(words)
    if word.lower() != "frames":
        raise MocapFormatError(path, f"expected 'Frames:' after MOTION, found {shorten(word)!r}", line)
    line, count = next(words)
    if not count.isdigit():
        raise MocapFormatError(path, f"'Frames:' {shorten(count)!r} is not a whole number", line)
    frames = int(count)
    if frames == 0:
        raise MocapFormatError(path, "Frames: 0, there is nothing to imitate", line)
    line, word = next(words)
    key = word.lower()
    if key == "frame":
        key += " " + next(words)[1].lower()
    if key not in ("frame time", "frametime"):
        raise MocapFormatError(path, f"expected 'Frame Time:', found {shorten(key)!r}", line)
    line, ft_txt = next(words)
    frame_time = parse_float(path, line, ft_txt, "Frame Time")
    if frame_time <= 0:
        raise MocapFormatError(path, f"Frame Time {ft_txt} must be positive", line)
    return frames, frame_time


def parse_bvh(path):
    """Parse a BVH file -> (Skeleton in file units/axes, Motion, fps). Raises MocapFormatError."""
    tok = _Tokens(path, read_text(path).splitlines())
    tok.expect("HIERARCHY")
    tok.expect("ROOT")
    joints, channels = [], []
    _parse_joint(tok, joints, channels, -1, _read_name(tok))
    word = tok.peek()
    if word is None:
        raise MocapFormatError(path, "no MOTION section: the file has a skeleton but no animation", tok.line())
    if word.lower() == "root":
        raise MocapFormatError(path, "more than one ROOT: only one skeleton per file is supported", tok.line())
    if word.lower() != "motion":
        raise MocapFormatError(path, f"expected MOTION after the skeleton, found {shorten(word)!r}", tok.line())
    tok.next("MOTION")
    if not channels:
        raise MocapFormatError(path, "the skeleton has no channels: nothing moves", tok.line())
    frames, frame_time = _parse_header(tok)
    data = _read_rows(path, tok.rest(), frames, len(channels))
    return _to_motion(joints, channels, data, snap_fps(1.0 / frame_time))


def _read_rows(path, lines, frames, nchan):
    """(frames, nchan) floats from the data lines [(number, text)]; names the line of any bad row.

    One row per line is the norm; when few lines hold exactly nchan values the rows are
    wrapped (or all on one line) and the values are read as one stream. Rows beyond the
    declared count are ignored, as other readers do (some exporters write one extra).
    """
    rows = [(n, r) for n, r in ((n, s.split()) for n, s in lines) if r]
    last_line = rows[-1][0] if rows else lines[-1][0]
    full = sum(len(r) == nchan for _, r in rows[:frames])
    if rows and 2 * full >= min(len(rows), frames):
        for k, (n, r) in enumerate(rows[:frames]):
            if len(r) != nchan:
                ends = k == len(rows) - 1 and len(r) < nchan
                what = "the file ends inside this data row" if ends else "data row"
                raise MocapFormatError(path, f"{what}: {len(r)} values, expected {nchan} (one per channel)", n)
        if len(rows) < frames:
            raise MocapFormatError(path, f"Frames: {frames} declared but only {len(rows)} data rows", last_line)
        rows = rows[:frames]
        values = [t for _, r in rows for t in r]
        line_of = lambda k: rows[k // nchan][0]  # noqa: E731 (only needed for an error)
    else:
        values = [t for _, r in rows for t in r]
        if len(values) < frames * nchan:
            raise MocapFormatError(path, f"Frames: {frames} declared with {nchan} channels needs {frames * nchan} values, "
                                         f"the file has {len(values)}", last_line)
        values = values[:frames * nchan]
        line_of = [n for n, r in rows for _ in r].__getitem__
    try:
        data = np.array(values, dtype=float)
    except ValueError:
        for k, t in enumerate(values):
            parse_float(path, line_of(k), t, f"value (channel {k % nchan + 1})")
        raise
    bad = np.flatnonzero(~np.isfinite(data))
    if bad.size:
        k = bad[0]
        raise MocapFormatError(path, f"value {values[k]!r} is not a finite number (channel {k % nchan + 1})", line_of(k))
    return data.reshape(frames, nchan)


def _relative_translations(joints, channels, data):
    """Joints whose position channels are a displacement from OFFSET rather than the position.

    Blender and MotionBuilder read a non-root joint's position channels as its local position
    (replacing OFFSET; Bandai's files write OFFSET itself there), while MakeHuman writes the
    displacement from OFFSET (zeros in the rest pose). The file is one or the other: it is
    'relative' when, over the joints whose OFFSET is not zero, the channel values lie closer to
    zero than to OFFSET for most of them. Returns that verdict (a bool).
    """
    votes = []
    for j, joint in enumerate(joints):
        cols = [(c, axis) for c, (jj, kind, axis) in enumerate(channels) if jj == j and kind == "t"]
        if joint.parent < 0 or not cols:
            continue
        off = joint.offset[[a for _, a in cols]]
        if not np.any(off):
            continue
        vals = data[:, [c for c, _ in cols]]
        votes.append(np.median(np.linalg.norm(vals, axis=1)) < np.median(np.linalg.norm(vals - off, axis=1)))
    return bool(votes) and 2 * sum(votes) > len(votes)


def _to_motion(joints, channels, data, fps):
    """Split the channel columns into per-joint angles (radians) and translations."""
    skeleton = Skeleton(joints)
    frames = data.shape[0]
    angles = np.zeros((frames, skeleton.ndof))
    translations = np.broadcast_to(np.array([j.offset for j in joints]), (frames, len(joints), 3)).copy()
    relative = _relative_translations(joints, channels, data)
    next_dof = [s.start for s in skeleton.dof_slices]
    for col, (j, kind, axis) in enumerate(channels):
        if kind == "r":
            angles[:, next_dof[j]] = np.deg2rad(data[:, col])
            next_dof[j] += 1
        elif relative and joints[j].parent >= 0:
            translations[:, j, axis] += data[:, col]
        else:
            translations[:, j, axis] = data[:, col]
    # Files wrap angles to (-180, 180]; unwrapping keeps the motion continuous for
    # interpolation and finite differences (a 179 -> -179 step is 2 degrees, not 358).
    return skeleton, Motion(angles=np.unwrap(angles, axis=0), translations=translations), fps
