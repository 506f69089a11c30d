"""Reading text files, and numbers from them, with errors that name the file and line."""
import math

from ..errors import MocapFormatError


def read_text(path):
    """The file's text; an unreadable, empty or binary file is a MocapFormatError."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise MocapFormatError(path, f"cannot read the file ({e.strerror})") from None
    if not raw.strip():
        raise MocapFormatError(path, "the file is empty")
    if b"\0" in raw:
        raise MocapFormatError(path, "the file is binary, not text")
    # utf-8-sig drops a byte-order mark, which some Windows exporters write.
    text = raw.decode("utf-8-sig", errors="replace")
    if text.count("\ufffd") > max(16, len(text) // 100):
        raise MocapFormatError(path, "the file is not text (it has many bytes that are not UTF-8)")
    return text


def shorten(token, n=40):
    """A token cut to n characters for an error message."""
    return token if len(token) <= n else token[:n] + "..."


def parse_float(path, line, token, what="value"):
    """float(token), refusing NaN, infinities and non-numbers with the line named."""
    try:
        value = float(token)
    except ValueError:
        raise MocapFormatError(path, f"{what} {shorten(token)!r} is not a number", line) from None
    if not math.isfinite(value):
        raise MocapFormatError(path, f"{what} {token!r} is not a finite number", line)
    return value


def snap_fps(fps):
    """Frame rate from a rounded frame time: 1/0.0083333 -> 120, while 23.976 stays 23.976."""
    nearest = round(fps)
    if nearest > 0 and abs(fps - nearest) / nearest < 1e-4:
        return float(nearest)
    return round(fps, 3)
