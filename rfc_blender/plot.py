"""The learning curve as pixels (numpy, no bpy, no matplotlib), with axes a user can read.

    img = curve_image(points, evals=evals, x_label="TRAINING TIME (MIN)", x_kind="time")

Left axis: the curve (imitation return per episode, blue); bottom axis: training time or
samples; right axis (when there are evaluations): the world MPJPE of each evaluation of
the deterministic policy, in mm (orange dot: played the clip to the end; red cross: fell;
green ring: the best so far, the policy Bake uses). A legend on top names the colours.
The same picture is shown in the panel (PANEL_SIZE) and left beside the job at 2x
(`scale=2`: every length and font pixel doubled, so both read the same).
"""
import math

import numpy as np

from . import pixfont

BACKGROUND = (38, 38, 38, 255)
GRID = (62, 62, 62, 255)
AXES = (150, 150, 150, 255)
TEXT = (210, 210, 210, 255)
LINE = (90, 200, 255, 255)
EVAL = (255, 165, 60, 255)
FELL = (255, 80, 80, 255)
BEST = (120, 235, 120, 255)

PANEL_SIZE = (256, 160)
"""(width, height) at 1x: the panel shows the picture at this size, font pixels 1:1."""
MPJPE_CAP_MM = 500.0
"""The right axis ends here at most: a fallen evaluation (metres off) would flatten the rest;
points above it sit on the top edge."""


NICE = (1, 2, 2.5, 5, 10)
SECOND_AXIS_NICE = (1, 1.25, 1.5, 2, 2.5, 3, 4, 5, 6, 7.5, 8, 10)
"""Steps of the right axis, which must fit the left axis' number of intervals: finer, so
420 mm ends at 500 rather than 800."""


def nice_step(vmax, count=4, steps=NICE):
    """The smallest of steps x 10^k that splits [0, vmax] into at most `count` intervals."""
    raw = max(float(vmax), 1e-9) / count
    mag = 10.0 ** math.floor(math.log10(raw))
    return next(m * mag for m in steps if m * mag >= raw * (1 - 1e-9))


def _trim(text):
    return text.rstrip("0").rstrip(".") if "." in text else text


def tick_label(v, kind="plain"):
    """Text of a tick value (a multiple of a nice_step): 'count' as 50K / 1.5M (samples),
    otherwise with the decimals it has (0.025 stays 0.025, never rounded to a wrong 0.03)."""
    if kind == "count" and abs(v) >= 1e6:
        return _trim(f"{v / 1e6:.3f}") + "M"
    if kind == "count" and abs(v) >= 1e3:
        return _trim(f"{v / 1e3:.3f}") + "K"
    return _trim(f"{v:.4f}")


class Chart:
    """Where values land: the plot rectangle (pixel rows/columns of its edges) and the ranges
    of the bottom, left and right axes, each from 0; `px`, `py`, `py2` map values to pixels."""

    def __init__(self, left, top, right, bottom, x_ticks, y_ticks, y2_ticks):
        self.left, self.top, self.right, self.bottom = left, top, right, bottom
        self.x_ticks, self.y_ticks, self.y2_ticks = x_ticks, y_ticks, y2_ticks
        self.x_max, self.y_max = x_ticks[-1], y_ticks[-1]
        self.y2_max = y2_ticks[-1] if y2_ticks else None

    def px(self, x):
        return self.left + np.asarray(x, float) / self.x_max * (self.right - self.left)

    def py(self, y):
        return self.bottom - np.asarray(y, float) / self.y_max * (self.bottom - self.top)

    def py2(self, y2):
        return self.bottom - np.minimum(np.asarray(y2, float), self.y2_max) / self.y2_max * (self.bottom - self.top)


def _ticks(vmax, count=4):
    step = nice_step(vmax, count)
    n = max(1, math.ceil(vmax / step - 1e-9))
    return [k * step for k in range(n + 1)], n


def _clean(points):
    pts = [(float(x), float(y)) for x, y in points if y is not None and np.isfinite(y) and x is not None]
    return np.array(pts, float).reshape(-1, 2)


def chart(points, evals=(), width=PANEL_SIZE[0], height=PANEL_SIZE[1], x_kind="count", x_max=None, scale=1,
          y_kind="plain"):
    """The Chart of `curve_image` for the same arguments (tests use it to find where a value is drawn)."""
    s = scale
    pts = _clean(points)
    ev = [e for e in evals if e[1] is not None]
    xs = list(pts[:, 0]) + [float(e[0]) for e in ev] + [float(x_max or 0.0)]
    x_ticks, _ = _ticks(max(max(xs), 1.0 if x_kind == "count" else 0.1))
    y_ticks, n = _ticks(max(pts[:, 1].max() if len(pts) else 0.0, 1e-3))
    y2_ticks = []
    if ev:
        top2 = min(max(float(e[1]) for e in ev), MPJPE_CAP_MM)
        step2 = nice_step(max(top2, 1.0), n, SECOND_AXIS_NICE)  # n intervals: the grid serves both axes
        y2_ticks = [k * step2 for k in range(n + 1)]
    font_w = lambda labels: max(pixfont.text_size(t, s)[0] for t in labels)
    left = 3 * s + font_w([tick_label(v, y_kind) for v in y_ticks]) + 3 * s
    right_margin = (3 * s + font_w([tick_label(v) for v in y2_ticks]) + 3 * s) if ev else \
        pixfont.text_size(tick_label(x_ticks[-1], x_kind), s)[0] // 2 + 3 * s
    top = 3 * s + pixfont.HEIGHT * s + 6 * s
    bottom = height - 1 - (3 * s + 2 * pixfont.HEIGHT * s + 3 * s + 2 * s)
    return Chart(left, top, width - 1 - right_margin, bottom, x_ticks, y_ticks, y2_ticks)


def _brush(img, xs, ys, color, thick, box):
    """Stamp thick x thick squares centred at the points, clipped to box (x0, y0, x1, y1) inclusive."""
    x0, y0, x1, y1 = box
    lo = -(thick // 2)
    for dx in range(lo, lo + thick):
        for dy in range(lo, lo + thick):
            xi, yi = np.round(xs).astype(int) + dx, np.round(ys).astype(int) + dy
            keep = (xi >= x0) & (xi <= x1) & (yi >= y0) & (yi <= y1)
            img[yi[keep], xi[keep]] = color


def _polyline(img, px, py, color, thick, box):
    """A line through the points, sampled every half pixel."""
    if len(px) == 1:
        _brush(img, px, py, color, thick, box)
        return
    seg = np.hypot(np.diff(px), np.diff(py))
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] <= 0:
        _brush(img, px[:1], py[:1], color, thick, box)
        return
    t = np.linspace(0.0, cum[-1], int(cum[-1] * 2) + 2)
    _brush(img, np.interp(t, cum, px), np.interp(t, cum, py), color, thick, box)


def _marker(img, x, y, kind, color, s):
    """'dot' (filled disc), 'cross' (an x) or 'ring' around (x, y); radius in 1x pixels times s."""
    h, w = img.shape[:2]
    r = {"dot": 2, "cross": 2, "ring": 5}[kind] * s
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            d = math.hypot(dx, dy)
            if kind == "dot":
                on = d <= r + 0.3
            elif kind == "ring":
                on = r - s - 0.2 < d <= r + 0.3
            else:
                on = abs(abs(dx) - abs(dy)) < s
            xi, yi = int(round(x)) + dx, int(round(y)) + dy
            if on and 0 <= xi < w and 0 <= yi < h:
                img[yi, xi] = color


def _legend(img, items, s):
    """Swatches and names left to right along the top edge."""
    x, y = 3 * s, 3 * s
    mid = y + pixfont.HEIGHT * s // 2
    for kind, color, text in items:
        if kind == "line":
            img[mid - s // 2:mid - s // 2 + s + 1, x:x + 8 * s] = color
            x += 8 * s
        else:
            _marker(img, x + 5 * s, mid, kind, color, s)
            x += 11 * s
        x = pixfont.draw_text(img, text, x + 2 * s, y, color, s)[2] + 7 * s


def curve_image(points, width=PANEL_SIZE[0], height=PANEL_SIZE[1], evals=(), x_label="SAMPLES", y_label="RETURN",
                x_kind="count", x_max=None, scale=1, y_kind="plain"):
    """RGBA uint8 (height, width, 4), row 0 at the top.

    points: (x, y) of the curve (y None = no value that iteration). evals: (x, mpjpe_mm,
    success, best) per evaluation, best True for the one to highlight. x_kind "count" labels
    ticks 50K / 1.5M, other kinds ("time") plainly; x_max: the axis reaches at least this (the budget).
    """
    s = scale
    img = np.empty((height, width, 4), np.uint8)
    img[:] = BACKGROUND
    c = chart(points, evals, width, height, x_kind, x_max, s, y_kind)
    box = (c.left, c.top, c.right, c.bottom)
    tick_y = [int(round(float(c.py(v)))) for v in c.y_ticks]
    for k, y in enumerate(tick_y):
        img[y, c.left:c.right + 1] = GRID
        pixfont.draw_text(img, tick_label(c.y_ticks[k], y_kind), c.left - 3 * s, y - pixfont.HEIGHT * s // 2, LINE,
                          s, "right")
        if c.y2_ticks:
            pixfont.draw_text(img, tick_label(c.y2_ticks[k]), c.right + 3 * s, y - pixfont.HEIGHT * s // 2, EVAL, s)
    for v in c.x_ticks:
        x = int(round(float(c.px(v))))
        img[c.top:c.bottom + 1, x] = GRID
        img[c.bottom:c.bottom + 2 * s + 1, x] = AXES
        pixfont.draw_text(img, tick_label(v, x_kind), x, c.bottom + 3 * s + 1, TEXT, s, "center")
    pixfont.draw_text(img, x_label, (c.left + c.right) / 2, c.bottom + (6 + pixfont.HEIGHT) * s + 1, TEXT, s, "center")
    img[c.bottom:c.bottom + s, c.left:c.right + 1] = AXES
    img[c.top:c.bottom + 1, c.left:c.left + s] = AXES
    if c.y2_ticks:
        img[c.top:c.bottom + 1, c.right - s + 1:c.right + 1] = AXES
    pts = _clean(points)
    if len(pts):
        _polyline(img, c.px(pts[:, 0]), c.py(np.clip(pts[:, 1], 0, None)), LINE, s + 1, box)
    else:
        pixfont.draw_text(img, "NO EPISODES YET", (c.left + c.right) / 2, (c.top + c.bottom) / 2 - 3 * s, TEXT, s,
                          "center")
    ev = [e for e in evals if e[1] is not None]
    legend = [("line", LINE, y_label)]
    if ev:
        ex, ey = c.px([e[0] for e in ev]), c.py2([e[1] for e in ev])
        _polyline(img, ex, ey, tuple(int(v * 0.6) for v in EVAL[:3]) + (255,), s, box)
        for (x, mm, ok, best), px, py in zip(ev, ex, ey):
            _marker(img, px, py, "dot" if ok else "cross", EVAL if ok else FELL, s)
        legend.append(("dot", EVAL, "MPJPE MM"))
        if not all(e[2] for e in ev):
            legend.append(("cross", FELL, "FELL"))
        for (x, mm, ok, best), px, py in zip(ev, ex, ey):
            if best:
                _marker(img, px, py, "ring", BEST, s)
                legend.append(("ring", BEST, f"BEST {mm:.0f} MM"))
    _legend(img, legend, s)
    return img
