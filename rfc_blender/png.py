"""A minimal PNG writer and Blender's pixel order for numpy RGBA images: no bpy, no PIL.

The learning curve and the batch filmstrip are written with it; the panel hands the
same pixels to Blender (`to_blender_pixels`).
"""
import os
import struct
import zlib

import numpy as np


def write_png(path, rgba):
    """Write an RGBA uint8 image (height, width, 4), row 0 at the top, as a PNG file (atomically:
    the panel may be loading the previous version)."""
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
    os.replace(tmp, path)
    return path


def to_blender_pixels(rgba):
    """Flat float32 RGBA for `Image.pixels.foreach_set` (Blender's row 0 is the bottom)."""
    return (np.asarray(rgba, np.float32)[::-1] / 255.0).ravel()
