"""The learning curve as pixels (numpy) and a minimal PNG writer: no bpy, no matplotlib.

The same picture is shown in the panel (as a preview icon loaded from the PNG) and left
beside the job by the batch `preview` command.
"""
import struct
import zlib

import numpy as np

BACKGROUND = (38, 38, 38, 255)
GRID = (70, 70, 70, 255)
AXES = (150, 150, 150, 255)
LINE = (90, 200, 255, 255)
MARGIN = 6


def curve_image(points, width=320, height=160):
    """RGBA uint8 (height, width, 4), row 0 at the top: y (imitation return) against x (samples).

    Both axes start at zero (the return is a sum of rewards in [0, 1] per step, so it is
    never negative) and end at the largest value so far; faint lines mark quarters.
    """
    img = np.empty((height, width, 4), np.uint8)
    img[:] = BACKGROUND
    x0, x1, y0, y1 = MARGIN, width - MARGIN - 1, height - MARGIN - 1, MARGIN
    for q in (0.25, 0.5, 0.75, 1.0):
        img[int(round(y0 + q * (y1 - y0))), x0:x1 + 1] = GRID
        img[y1:y0 + 1, int(round(x0 + q * (x1 - x0)))] = GRID
    img[y0, x0:x1 + 1] = AXES
    img[y1:y0 + 1, x0] = AXES
    pts = np.array([(float(s), float(v)) for s, v in points if v is not None and np.isfinite(v)], float).reshape(-1, 2)
    if len(pts) == 0:
        return img
    xmax = max(pts[:, 0].max(), 1.0)
    ymax = max(pts[:, 1].max(), 1e-6)
    px = x0 + pts[:, 0] / xmax * (x1 - x0)
    py = y0 + np.clip(pts[:, 1], 0, None) / ymax * (y1 - y0)
    if len(pts) == 1:
        px, py = np.array([x0, px[0]]), np.array([py[0], py[0]])
    seg = np.hypot(np.diff(px), np.diff(py))
    n = int(max(2, seg.sum() * 2 + 2))
    t = np.linspace(0, 1, n)
    cum = np.concatenate([[0], np.cumsum(seg)])
    cum = cum / cum[-1] if cum[-1] > 0 else np.linspace(0, 1, len(px))
    xs, ys = np.interp(t, cum, px), np.interp(t, cum, py)
    for dx in (0, 1):
        for dy in (0, 1):
            xi = np.clip(np.round(xs).astype(int) + dx, 0, width - 1)
            yi = np.clip(np.round(ys).astype(int) + dy, 0, height - 1)
            img[yi, xi] = LINE
    return img


def write_png(path, rgba):
    """Write an RGBA uint8 image (height, width, 4), row 0 at the top, as a PNG file."""
    rgba = np.ascontiguousarray(rgba, dtype=np.uint8)
    h, w = rgba.shape[:2]
    raw = b"".join(b"\x00" + rgba[r].tobytes() for r in range(h))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    tmp = str(path) + ".tmp"
    with open(tmp, "wb") as f:
        f.write(png)
    import os

    os.replace(tmp, path)
    return path


def to_blender_pixels(rgba):
    """Flat float32 RGBA for `Image.pixels.foreach_set` (Blender's row 0 is the bottom)."""
    return (np.asarray(rgba, np.float32)[::-1] / 255.0).ravel()
