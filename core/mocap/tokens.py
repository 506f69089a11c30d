"""Reading text files as (line number, token) streams, with errors that name the line."""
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
    return raw.decode("utf-8", errors="replace")


def parse_float(path, line, token, what="value"):
    """float(token), refusing NaN, infinities and non-numbers with the line named."""
    try:
        value = float(token)
    except ValueError:
        raise MocapFormatError(path, f"{what} {token!r} is not a number", line) from None
    if not math.isfinite(value):
        raise MocapFormatError(path, f"{what} {token!r} is not a finite number", line)
    return value


def snap_fps(fps):
    """Frame rate from a rounded frame time: 1/0.0083333 -> 120, while 23.976 stays 23.976."""
    nearest = round(fps)
    if nearest > 0 and abs(fps - nearest) / nearest < 1e-4:
        return float(nearest)
    return round(fps, 3)
