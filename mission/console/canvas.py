"""A small braille canvas: a 2-D dot grid drawn in metres, rendered as Rich Text.

Each terminal cell holds 2 x 4 dots (Unicode braille, U+2800..U+28FF), so a 40 x 20 cell
view is an 80 x 80 dot grid. :class:`BrailleCanvas` maps world coordinates (``x`` to the
right, ``y`` up) onto that grid with one scale for both axes (a metre is as long across as
up, as terminal cells are about twice as tall as wide), draws points, lines, circles and
rectangles in a style per dot, and overlays text labels on whole cells. The projection and
the rasterisation are pure and unit-tested; nothing here knows about vehicles.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from rich.text import Text

BRAILLE_BASE = 0x2800
# bit of the dot at (column 0..1, row 0..3) inside a cell (the Unicode braille layout)
DOT_BITS = ((0x01, 0x02, 0x04, 0x40), (0x08, 0x10, 0x20, 0x80))


def fit_limits(
    lo: Sequence[float], hi: Sequence[float], cols: int, rows: int
) -> tuple[tuple[float, float], tuple[float, float]]:
    """x and y limits covering ``lo..hi`` at one scale (m per dot) on cols x rows cells."""
    w, h = 2 * cols, 4 * rows
    span_x, span_y = max(hi[0] - lo[0], 1e-9), max(hi[1] - lo[1], 1e-9)
    scale = max(span_x / w, span_y / h)
    cx, cy = (lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2
    return (cx - scale * w / 2, cx + scale * w / 2), (cy - scale * h / 2, cy + scale * h / 2)


class BrailleCanvas:
    """cols x rows cells of braille dots spanning ``xlim`` x ``ylim`` (world units)."""

    def __init__(
        self, cols: int, rows: int, xlim: tuple[float, float], ylim: tuple[float, float]
    ) -> None:
        if cols < 1 or rows < 1:
            raise ValueError(f"canvas needs at least 1 x 1 cells, got {cols} x {rows}")
        if not (xlim[1] > xlim[0] and ylim[1] > ylim[0]):
            raise ValueError(f"limits must increase, got x {xlim}, y {ylim}")
        self.cols, self.rows = cols, rows
        self.xlim, self.ylim = xlim, ylim
        self.width, self.height = 2 * cols, 4 * rows  # dots
        self._bits = [[0] * cols for _ in range(rows)]
        self._style: list[list[str]] = [[""] * cols for _ in range(rows)]
        self._labels: dict[tuple[int, int], tuple[str, str]] = {}

    # ---- projection -----------------------------------------------------------------------
    def to_dot(self, x: float, y: float) -> tuple[int, int] | None:
        """The dot (column, row from the top) at world (x, y); None outside the canvas."""
        if not (math.isfinite(x) and math.isfinite(y)):
            return None
        (x0, x1), (y0, y1) = self.xlim, self.ylim
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return None
        c = min(int((x - x0) / (x1 - x0) * self.width), self.width - 1)
        r = min(int((y1 - y) / (y1 - y0) * self.height), self.height - 1)
        return c, r

    def to_cell(self, x: float, y: float) -> tuple[int, int] | None:
        dot = self.to_dot(x, y)
        return None if dot is None else (dot[0] // 2, dot[1] // 4)

    # ---- drawing --------------------------------------------------------------------------
    def set_dot(self, c: int, r: int, style: str = "") -> None:
        if 0 <= c < self.width and 0 <= r < self.height:
            self._bits[r // 4][c // 2] |= DOT_BITS[c % 2][r % 4]
            self._style[r // 4][c // 2] = style

    def point(self, x: float, y: float, style: str = "") -> None:
        dot = self.to_dot(x, y)
        if dot is not None:
            self.set_dot(*dot, style)

    def line(self, p: Sequence[float], q: Sequence[float], style: str = "") -> None:
        """A straight line from p to q (clipped dot by dot)."""
        (x0, x1), (y0, y1) = self.xlim, self.ylim
        sx, sy = self.width / (x1 - x0), self.height / (y1 - y0)
        n = int(max(abs(q[0] - p[0]) * sx, abs(q[1] - p[1]) * sy)) + 1
        if not math.isfinite(n) or n > 100_000:
            return
        for i in range(n + 1):
            f = i / n
            self.point(p[0] + (q[0] - p[0]) * f, p[1] + (q[1] - p[1]) * f, style)

    def polyline(self, points: Iterable[Sequence[float]], style: str = "") -> None:
        prev = None
        for pt in points:
            if prev is not None:
                self.line(prev, pt, style)
            prev = pt

    def circle(self, centre: Sequence[float], radius: float, style: str = "") -> None:
        n = 48
        pts = [
            (centre[0] + radius * math.cos(2 * math.pi * i / n),
             centre[1] + radius * math.sin(2 * math.pi * i / n))
            for i in range(n + 1)
        ]
        self.polyline(pts, style)

    def rect(self, lo: Sequence[float], hi: Sequence[float], style: str = "") -> None:
        (a, b), (c, d) = (lo[0], lo[1]), (hi[0], hi[1])
        self.polyline([(a, b), (c, b), (c, d), (a, d), (a, b)], style)

    def label(self, x: float, y: float, text: str, style: str = "") -> None:
        """Text over whole cells, starting at the cell of (x, y) (clipped at the edge)."""
        cell = self.to_cell(x, y)
        if cell is None:
            return
        c, r = cell
        for i, ch in enumerate(text):
            if c + i < self.cols:
                self._labels[(c + i, r)] = (ch, style)

    # ---- output ---------------------------------------------------------------------------
    def char_at(self, c: int, r: int) -> str:
        if (c, r) in self._labels:
            return self._labels[(c, r)][0]
        bits = self._bits[r][c]
        return chr(BRAILLE_BASE + bits) if bits else " "

    def lines(self) -> list[Text]:
        """One Rich Text per cell row, dots in the style last drawn into each cell (runs of
        one style are one span: a terminal redraw costs per span)."""
        out = []
        for r in range(self.rows):
            chars: list[str] = []
            spans: list[tuple[int, int, str]] = []
            run_style, run_start = "", 0
            for c in range(self.cols):
                if (c, r) in self._labels:
                    ch, style = self._labels[(c, r)]
                elif self._bits[r][c]:
                    ch, style = chr(BRAILLE_BASE + self._bits[r][c]), self._style[r][c]
                else:
                    ch, style = " ", run_style  # a blank takes any style: no new span
                if style != run_style:
                    if run_style and c > run_start:
                        spans.append((run_start, c, run_style))
                    run_style, run_start = style, c
                chars.append(ch)
            if run_style and self.cols > run_start:
                spans.append((run_start, self.cols, run_style))
            t = Text("".join(chars))
            for a, b, style in spans:
                t.stylize(style, a, b)
            out.append(t)
        return out

    def plain(self) -> str:
        return "\n".join(line.plain for line in self.lines())


def _tick(v: float) -> str:
    """A tick label in whole metres (never "-0")."""
    return str(int(round(v)) or 0)


def axes_rows(
    canvas: BrailleCanvas, title: str, x_name: str, y_name: str, margin: int = 6
) -> list[Text]:
    """The canvas framed by a title, y tick labels on the left and x tick labels below (m),
    one Text per terminal row."""
    (x0, x1), (y0, y1) = canvas.xlim, canvas.ylim
    out = [Text(title, style="bold")]
    ticks = {0: y1, canvas.rows // 2: (y0 + y1) / 2, canvas.rows - 1: y0}
    for r, line in enumerate(canvas.lines()):
        label = f"{_tick(ticks[r]):>{margin - 2}} " if r in ticks else " " * (margin - 1)
        row = Text(label + "│", style="dim")
        row.append_text(line)
        out.append(row)
    out.append(Text(" " * (margin - 1) + "└" + "─" * canvas.cols, style="dim"))
    left, mid, right = _tick(x0), _tick((x0 + x1) / 2), _tick(x1)
    axis = [" "] * (canvas.cols + 1)
    for pos, s in ((0, left), ((canvas.cols - len(mid)) // 2, mid),
                   (canvas.cols + 1 - len(right), right)):
        for i, ch in enumerate(s):
            if 0 <= pos + i < len(axis):
                axis[pos + i] = ch
    out.append(Text(" " * margin + "".join(axis), style="dim"))
    out.append(Text(" " * margin + f"{x_name} m, {y_name} up", style="dim"))
    return out


def with_axes(
    canvas: BrailleCanvas, title: str, x_name: str, y_name: str, margin: int = 6
) -> Text:
    """:func:`axes_rows` as one Text."""
    return Text("\n").join(axes_rows(canvas, title, x_name, y_name, margin))
