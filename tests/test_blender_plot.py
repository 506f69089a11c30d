"""The learning-curve picture without Blender (plot, pixfont): the tick numbers are the font's
digits drawn beside the grid lines they name, the evaluations sit where those numbers say
(the best one ringed), and the 2x picture is the same drawing with doubled pixels."""
import sys

import numpy as np
import pytest

from blender.runner import ROOT

if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from rfc_blender import pixfont, plot  # noqa: E402

PTS = [(m, 20 + 30 * m) for m in np.linspace(0.1, 2.6, 40)]
EVALS = [(0.5, 420.0, False, False), (1.0, 180.0, True, False), (2.0, 85.0, True, True), (2.5, 92.0, True, False)]


def render(scale, evals=EVALS, points=PTS):
    w, h = plot.PANEL_SIZE[0] * scale, plot.PANEL_SIZE[1] * scale
    img = plot.curve_image(points, w, h, evals=evals, x_label="TRAINING TIME (MIN)", x_kind="time", x_max=3.0,
                           scale=scale)
    return img, plot.chart(points, evals, w, h, "time", 3.0, scale)


def ink(img, color):
    return (img == color).all(axis=-1)


def test_font_glyphs_and_text():
    digits = [pixfont.glyph(d) for d in "0123456789"]
    assert all(g.shape == (7, 5) and g.any() for g in digits)
    assert len({g.tobytes() for g in digits}) == 10, "every digit looks different"
    assert (pixfont.glyph("m") == pixfont.glyph("M")).all() and (pixfont.glyph("~") == pixfont.glyph("?")).all()
    mask = pixfont.text_mask("10")
    assert mask.shape == (7, 11) and (mask[:, :5] == pixfont.glyph("1")).all() and not mask[:, 5].any()
    assert (pixfont.text_mask("10", 2) == mask.repeat(2, 0).repeat(2, 1)).all()
    img = np.zeros((20, 30, 4), np.uint8)
    box = pixfont.draw_text(img, "42", 28, 3, (1, 2, 3, 255), anchor="right")
    assert box == (17, 3, 28, 10) and (ink(img, (1, 2, 3, 255))[3:10, 17:28] == pixfont.text_mask("42")).all()
    assert ink(img, (1, 2, 3, 255)).sum() == pixfont.text_mask("42").sum(), "nothing drawn outside the text"


def test_tick_labels_and_steps():
    assert [plot.nice_step(v) for v in (1.0, 3.0, 150, 420, 0.1)] == [0.25, 1.0, 50, 200, 0.025]
    assert plot.tick_label(0.025) == "0.025" and plot.tick_label(2.0) == "2" and plot.tick_label(0.5) == "0.5"
    assert plot.tick_label(150000, "count") == "150K" and plot.tick_label(1.25e6, "count") == "1.25M"


def _region(img, text, x, y, s, anchor):
    mask = pixfont.text_mask(text, s)
    h, w = mask.shape
    x0 = int(round(x - {"left": 0, "center": w / 2, "right": w}[anchor]))
    return img[int(round(y)):int(round(y)) + h, x0:x0 + w], mask


@pytest.mark.parametrize("s", [1, 2])
def test_axes_carry_their_numbers_and_units(s):
    img, c = render(s)
    assert img.shape == (160 * s, 256 * s, 4)
    assert c.y_ticks == [0, 25, 50, 75, 100] and c.y2_ticks == [0, 125, 250, 375, 500] and c.x_ticks == [0, 1, 2, 3]
    half = pixfont.HEIGHT * s // 2
    for v, v2 in zip(c.y_ticks, c.y2_ticks):
        y = round(float(c.py(v)))
        region, mask = _region(img, plot.tick_label(v), c.left - 3 * s, y - half, s, "right")
        assert (ink(region, plot.LINE) == mask).all(), f"left tick {v}"
        region, mask = _region(img, plot.tick_label(v2), c.right + 3 * s, y - half, s, "left")
        assert (ink(region, plot.EVAL) == mask).all(), f"right tick {v2}"
    for v in c.x_ticks:
        region, mask = _region(img, plot.tick_label(v), round(float(c.px(v))), c.bottom + 3 * s + 1, s, "center")
        assert (ink(region, plot.TEXT) == mask).all(), f"x tick {v}"
    region, mask = _region(img, "TRAINING TIME (MIN)", (c.left + c.right) / 2, c.bottom + (6 + 7) * s + 1, s,
                           "center")
    assert (ink(region, plot.TEXT) == mask).all()
    for text, color in (("RETURN", plot.LINE), ("MPJPE MM", plot.EVAL), ("FELL", plot.FELL), ("BEST 85 MM", plot.BEST)):
        legend = ink(img[3 * s:10 * s], color)
        mask = pixfont.text_mask(text, s)
        hits = [x for x in range(legend.shape[1] - mask.shape[1]) if (legend[:, x:x + mask.shape[1]] & mask == mask).all()]
        assert hits, f"legend {text!r}"


def _grid(img, c, s):
    """Rows and columns of the grid lines as drawn (read from the pixels, not from the chart)."""
    inside = img[c.top:c.bottom + 1, c.left + s:c.right - s]
    rows = [c.top + r for r in range(inside.shape[0]) if ink(inside[r], plot.GRID).mean() > 0.5]
    band = img[c.top + 1:c.top + 8 * s, :]
    cols = [x for x in range(c.left + s, c.right - s) if ink(band[:, x], plot.GRID).all()]
    return sorted(rows + [c.bottom]), [c.left] + cols + [c.right]


@pytest.mark.parametrize("s", [1, 2])
def test_evaluations_sit_where_their_values_say(s):
    img, c = render(s)
    rows, cols = _grid(img, c, s)
    assert len(rows) == 5 and len(cols) == 4
    y2_at = lambda mm: np.interp(mm, [0, 500], [rows[-1], rows[0]])  # the right axis reads 0..500 bottom to top
    x_at = lambda minutes: np.interp(minutes, [0, 3], [cols[0], cols[-1]])
    box = np.zeros(img.shape[:2], bool)
    box[c.top:c.bottom + 1, c.left:c.right + 1] = True
    ring = np.argwhere(ink(img, plot.BEST) & box)
    assert len(ring) > 12 * s, "the best evaluation is ringed"
    cy, cx = ring.mean(axis=0)
    assert abs(cx - x_at(2.0)) < 0.6 and abs(cy - y2_at(85.0)) < 0.6, (cx, cy)
    for minutes, mm, ok, best in EVALS:
        x, y = int(round(x_at(minutes))), int(round(y2_at(mm)))
        color = plot.EVAL if ok else plot.FELL
        window = ink(img[y - 2 * s:y + 2 * s + 1, x - 2 * s:x + 2 * s + 1], color)
        assert window[2 * s, 2 * s] and window.sum() >= 9 * s * s, (minutes, mm)
    on_line = np.argwhere(ink(img, plot.LINE) & box)
    assert len(on_line) > 100 * s, "the return is drawn"


def test_off_scale_fall_sits_on_the_top_edge_and_an_empty_job_says_so():
    img, c = render(1, evals=[(0.5, 2400.0, False, True), (1.0, 300.0, True, False)])
    assert c.y2_max == 500.0, "a fall metres off does not flatten the other points"
    fell = np.argwhere(ink(img, plot.FELL))
    assert abs(fell[fell[:, 0] > c.top - 3].mean(axis=0)[0] - c.top) < 0.6
    img, c = render(1, evals=[], points=[])
    region, mask = _region(img, "NO EPISODES YET", (c.left + c.right) / 2, (c.top + c.bottom) / 2 - 3, 1, "center")
    assert (ink(region, plot.TEXT) == mask).all()
