"""The braille canvas: projection of metres onto dots, rasterisation, labels, axes."""

import pytest

from mission.console.canvas import (
    BRAILLE_BASE,
    DOT_BITS,
    BrailleCanvas,
    fit_limits,
    with_axes,
)


def test_projection_corners_and_centre():
    c = BrailleCanvas(10, 5, (-10.0, 10.0), (-5.0, 5.0))  # 20 x 20 dots, 1 m per dot in x
    assert (c.width, c.height) == (20, 20)
    assert c.to_dot(-10.0, 5.0) == (0, 0)  # top left
    assert c.to_dot(10.0, -5.0) == (19, 19)  # bottom right: the upper edge is in the grid
    assert c.to_dot(0.0, 0.0) == (10, 10)
    assert c.to_dot(0.99, 0.0) == (10, 10)
    assert c.to_dot(1.0, 0.0) == (11, 10)
    assert c.to_dot(10.01, 0.0) is None
    assert c.to_dot(float("nan"), 0.0) is None
    assert c.to_cell(0.0, 0.0) == (5, 2)


def test_one_dot_sets_its_braille_bit():
    c = BrailleCanvas(2, 1, (0.0, 4.0), (0.0, 4.0))  # 4 x 4 dots
    c.set_dot(0, 0)
    assert c.char_at(0, 0) == chr(BRAILLE_BASE + 0x01)
    c.set_dot(1, 3)
    assert c.char_at(0, 0) == chr(BRAILLE_BASE + 0x01 + 0x80)
    c.set_dot(2, 1)
    assert c.char_at(1, 0) == chr(BRAILLE_BASE + 0x02)
    c.set_dot(99, 0)  # outside: ignored
    assert c.plain() == chr(BRAILLE_BASE + 0x81) + chr(BRAILLE_BASE + 0x02)


def test_full_cells_and_empty_cells():
    c = BrailleCanvas(1, 1, (0.0, 2.0), (0.0, 4.0))
    for col in range(2):
        for row in range(4):
            c.set_dot(col, row)
    assert c.char_at(0, 0) == "\u28ff"
    assert BrailleCanvas(3, 1, (0.0, 1.0), (0.0, 1.0)).plain() == "   "


def test_line_is_continuous_dot_by_dot():
    c = BrailleCanvas(10, 5, (0.0, 20.0), (0.0, 20.0))  # 1 m per dot
    c.line((0.0, 0.0), (19.5, 19.5))
    dots = {(col, row) for row in range(20) for col in range(20)
            if c._bits[row // 4][col // 2] & DOT_BITS[col % 2][row % 4]}
    assert {(i, 19 - i) for i in range(20)} <= dots  # the diagonal, every dot
    assert len(dots) == 20


def test_circle_and_rect_stay_on_their_outline():
    c = BrailleCanvas(20, 10, (-10.0, 10.0), (-10.0, 10.0))  # 0.5 m per dot
    c.circle((0.0, 0.0), 4.0)
    assert c.char_at(10, 5) == " "  # the centre cell stays empty
    assert c.to_cell(4.0, 0.0) is not None and c.char_at(*c.to_cell(4.0, 0.0)) != " "
    r = BrailleCanvas(20, 10, (-10.0, 10.0), (-10.0, 10.0))
    r.rect((-10.0, -10.0), (10.0, 10.0))
    lines = r.plain().split("\n")
    assert all(ch != " " for ch in lines[0]) and all(ch != " " for ch in lines[-1])
    assert lines[5][1:-1].strip() == ""


def test_labels_overlay_whole_cells_and_clip():
    c = BrailleCanvas(4, 1, (0.0, 8.0), (0.0, 4.0))
    c.point(1.0, 1.0)
    c.label(6.5, 2.0, "12")  # starts at the last cell: the "2" is clipped
    assert c.plain() == chr(BRAILLE_BASE + 0x80) + "  1"  # dot (1, 3): bottom right


def test_fit_limits_keeps_one_scale():
    (x0, x1), (y0, y1) = fit_limits((-10, 0), (10, 15), 40, 10)  # 80 x 40 dots
    assert (x1 - x0) / 80 == pytest.approx((y1 - y0) / 40)
    assert (x0, x1) == (-15.0, 15.0) and (y0, y1) == pytest.approx((0.0, 15.0))


def test_axes_label_metres():
    c = BrailleCanvas(20, 5, (-10.0, 10.0), (0.0, 10.0))
    text = with_axes(c, "top", "x", "y").plain.split("\n")
    assert text[0] == "top"
    assert text[1].startswith("  10 │")
    assert text[5].startswith("   0 │")
    assert text[7].split() == ["-10", "0", "10"]
    assert text[8].strip() == "x m, y up"


def test_bad_canvas_raises():
    with pytest.raises(ValueError):
        BrailleCanvas(0, 1, (0, 1), (0, 1))
    with pytest.raises(ValueError):
        BrailleCanvas(1, 1, (1, 1), (0, 1))
