"""The console's widgets: fleet table, map (top and side view), hunt panel.

They draw a :class:`~mission.console.state.ConsoleView`; none of them talks to a backend.
"""

from __future__ import annotations

from collections import Counter
from itertools import accumulate
from typing import ClassVar, NamedTuple

import numpy as np
from rich.cells import cell_len, set_cell_size
from rich.segment import Segment
from rich.style import Style
from rich.text import Text
from textual import events
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal
from textual.geometry import Region, Size
from textual.scroll_view import ScrollView
from textual.strip import Strip
from textual.widgets import Footer, Input, RichLog, Static

from mission.console.canvas import BrailleCanvas, axes_rows, fit_limits
from mission.console.state import HuntInfo, MapData, VehicleRow
from protocol.payloads import Obstacle

COLUMNS: tuple[tuple[str, str, int], ...] = (  # key, label, width (cells)
    ("id", "ID", 3),
    ("link", "link", 4),
    ("hb", "hb s", 5),
    ("mode", "mode", 9),
    ("armed", "armed", 5),
    ("landed", "landed", 9),
    ("pos", "x, y, z (m)", 20),
    ("speed", "m/s", 5),
    ("batt", "batt", 4),
    ("vertex", "to vertex", 9),
    ("downwash", "downwash s", 10),
    ("warn", "warnings", 24),
)
_COLUMN_INDEX = {key: i for i, (key, _, _) in enumerate(COLUMNS)}
CELL_PAD = 1  # the fleet table's blank cells either side of a column's content
# where each column starts in the fleet table, and where the last ends
_COLUMN_X = (0, *accumulate(width + 2 * CELL_PAD for _, _, width in COLUMNS))
TABLE_WIDTH = _COLUMN_X[-1]


def _num(x: float | None, fmt: str = ".2f") -> str:
    return "-" if x is None or not np.isfinite(x) else format(x, fmt)


def row_cells(r: VehicleRow) -> tuple[Text | str, ...]:
    """The fleet-table cells of one vehicle (pure, for tests)."""
    link = Text(r.link, style="green" if r.link == "ok" else "bold red")
    # decimetres and 0.1 m/s: finer is estimator noise, and a changed cell re-renders its row
    pos = "-" if r.position is None else "{:6.1f} {:6.1f} {:5.1f}".format(*r.position)
    armed = Text("yes", style="bold yellow") if r.armed else Text("no", style="dim")
    warn = Text(", ".join(r.warnings), style="bold red") if r.warnings else ""
    return (
        str(r.sysid),
        link,
        _num(r.heartbeat_age_s, ".0f"),  # whole seconds: heartbeats come at 1 Hz
        r.mode,
        armed,
        r.landed,
        pos,
        _num(r.speed, ".1f"),
        "-" if r.battery is None else f"{r.battery:.0%}",
        _num(r.vertex_distance),
        _num(r.downwash_s, ".1f"),
        warn,
    )


class _RowStyles(NamedTuple):
    header: Style
    even: Style
    odd: Style
    cursor: Style


def _cell_key(cell: Text | str) -> object:
    """What a cell is drawn from: equal keys draw the same cell."""
    if isinstance(cell, Text):
        return (cell.plain, str(cell.style), tuple(cell.spans))
    return cell


def _fit(text: str, width: int) -> str:
    """``text`` in exactly ``width`` cells: padded with blanks, or cut with an ellipsis."""
    n = cell_len(text)
    if n <= width:
        return text + " " * (width - n)
    return set_cell_size(text, width - 1) + "…"


class FleetTable(ScrollView, can_focus=True):
    """A row per vehicle, keyed by sysid, in the order first shown; a fixed header line.

    Drawn with textual's line API: each row is rendered once into a :class:`Strip` and kept;
    :meth:`show` re-renders (and asks the screen to repaint) only the rows whose cells
    changed, and of those only the cells from the first changed to the last go to the
    terminal; a cursor move re-renders the two rows involved. (textual's DataTable renders
    every row in view again on any ``update_cell``: bench/bench_fleet_table.py.) Rows
    scrolled out of view are rendered when they come into it. The cursor (up / down, page
    up / down, home / end, a click) picks :attr:`selected_sysid`; the view follows it.
    """

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("up", "cursor_up", "cursor up", show=False),
        Binding("down", "cursor_down", "cursor down", show=False),
        Binding("pageup", "cursor_page_up", "page up", show=False),
        Binding("pagedown", "cursor_page_down", "page down", show=False),
        Binding("home", "cursor_first", "first", show=False),
        Binding("end", "cursor_last", "last", show=False),
    ]
    COMPONENT_CLASSES: ClassVar[set[str]] = {
        "fleet-table--header",
        "fleet-table--even-row",
        "fleet-table--odd-row",
        "fleet-table--cursor",
    }
    DEFAULT_CSS = """
    FleetTable {
        background: $surface;
        color: $foreground;
        height: auto;
        max-height: 100%;
        & > .fleet-table--header { background: $panel; color: $foreground; text-style: bold; }
        & > .fleet-table--even-row { background: $surface; }
        & > .fleet-table--odd-row { background: $surface-lighten-1 50%; }
        & > .fleet-table--cursor {
            background: $block-cursor-blurred-background;
            color: $block-cursor-blurred-foreground;
            text-style: $block-cursor-blurred-text-style;
        }
        &:focus > .fleet-table--cursor {
            background: $block-cursor-background;
            color: $block-cursor-foreground;
            text-style: $block-cursor-text-style;
        }
    }
    """

    def __init__(
        self,
        *,
        name: str | None = None,
        id: str | None = None,
        classes: str | None = None,
        disabled: bool = False,
    ) -> None:
        super().__init__(name=name, id=id, classes=classes, disabled=disabled)
        self._order: list[int] = []  # sysids, row by row
        self._cells: dict[int, tuple[Text | str, ...]] = {}
        self._keys: dict[int, tuple[object, ...]] = {}  # _cell_key of each cell
        self._strips: dict[int, Strip] = {}  # rendered rows, by sysid (absent: to render)
        self._header: Strip | None = None
        self._styles: _RowStyles | None = None
        self._width = TABLE_WIDTH  # of the strips: the table's, or the widget's if wider
        self.cursor_row = 0
        # what was rendered, for the tests and the benchmark: rows by sysid, and lines
        # (render_line calls: what the screen repainted, the header included)
        self.rows_rendered: Counter[int] = Counter()
        self.lines_rendered = 0
        self.virtual_size = Size(TABLE_WIDTH, 1)

    # ---- what the console uses --------------------------------------------------------------
    @property
    def row_count(self) -> int:
        return len(self._order)

    @property
    def selected_sysid(self) -> int | None:
        """The vehicle under the cursor (None: no rows yet)."""
        return self._order[self.cursor_row] if self._order else None

    def get_row(self, sysid: int | str) -> list[Text | str]:
        """The cells shown for ``sysid`` (KeyError if it has no row)."""
        return list(self._cells[int(sysid)])

    def get_cell(self, sysid: int | str, column: str) -> Text | str:
        """The cell shown for ``sysid`` in column ``column`` (a key of COLUMNS)."""
        return self._cells[int(sysid)][_COLUMN_INDEX[column]]

    def show(self, rows: tuple[VehicleRow, ...]) -> None:
        """Show ``rows``: a vehicle not seen yet gets a row at the end; the rows whose cells
        changed are redrawn, and only those."""
        changed: list[tuple[int, int, int]] = []  # row, from and to which cell across
        added = False
        for r in rows:
            cells = row_cells(r)
            keys = tuple(_cell_key(c) for c in cells)
            was = self._keys.get(r.sysid)
            if was is None:
                self._order.append(r.sysid)
                added = True
            elif keys == was:
                continue
            else:
                cols = [j for j, (a, b) in enumerate(zip(keys, was, strict=True)) if a != b]
                x0, x1 = _COLUMN_X[cols[0]], _COLUMN_X[cols[-1] + 1]
                changed.append((self._order.index(r.sysid), x0, x1))
            self._cells[r.sysid] = cells
            self._keys[r.sysid] = keys
            self._strips.pop(r.sysid, None)
        if added:  # a taller table: a new layout, which repaints all of it
            self.virtual_size = Size(TABLE_WIDTH, len(self._order) + 1)
        elif changed:
            self._refresh_rows(changed)

    def move_cursor(self, row: int) -> None:
        """Put the cursor on row ``row`` (clamped to the rows there are) and into view."""
        if not self._order:
            return
        row = max(0, min(row, len(self._order) - 1))
        if row != self.cursor_row:
            old, self.cursor_row = self.cursor_row, row
            for i in (old, row):
                if i < len(self._order):
                    self._strips.pop(self._order[i], None)
            self._refresh_rows([(old, 0, self._width), (row, 0, self._width)])
        self._follow_cursor()

    # ---- keys and mouse ---------------------------------------------------------------------
    def action_cursor_up(self) -> None:
        self.move_cursor(self.cursor_row - 1)

    def action_cursor_down(self) -> None:
        self.move_cursor(self.cursor_row + 1)

    def action_cursor_page_up(self) -> None:
        self.move_cursor(self.cursor_row - max(self._body_height(), 1))

    def action_cursor_page_down(self) -> None:
        self.move_cursor(self.cursor_row + max(self._body_height(), 1))

    def action_cursor_first(self) -> None:
        self.move_cursor(0)

    def action_cursor_last(self) -> None:
        self.move_cursor(len(self._order) - 1)

    def on_click(self, event: events.Click) -> None:
        offset = event.get_content_offset(self)
        if offset is not None and offset.y >= 1:  # not the header
            self.move_cursor(offset.y - 1 + self.scroll_offset.y)

    def on_resize(self, event: events.Resize) -> None:
        self._follow_cursor()

    def notify_style_update(self) -> None:
        # focus, theme, CSS: the rows are drawn in other colours (textual calls this seldom:
        # on such changes, not on a repaint)
        super().notify_style_update()
        self._styles = None
        self._header = None
        self._strips.clear()
        self.refresh()

    # ---- drawing ----------------------------------------------------------------------------
    def _body_height(self) -> int:
        """Rows that fit under the header."""
        return self.scrollable_content_region.height - 1

    def _follow_cursor(self) -> None:
        body = self._body_height()
        if body <= 0:
            return
        top = self.scroll_offset.y
        if self.cursor_row < top:
            self.scroll_to(y=self.cursor_row, animate=False)
        elif self.cursor_row >= top + body:
            self.scroll_to(y=self.cursor_row - body + 1, animate=False)

    def _refresh_rows(self, rows: list[tuple[int, int, int]]) -> None:
        """Ask for a repaint of these rows (index, from and to which cell across), of those
        in view: only what changed goes to the terminal (the row is rendered whole)."""
        (scroll_x, top), body = self.scroll_offset, self._body_height()
        regions = [
            Region(x0 - scroll_x, 1 + i - top, x1 - x0, 1)
            for i, x0, x1 in rows
            if top <= i < top + body
        ]
        if regions:
            self.refresh(*regions)

    def _row_styles(self) -> _RowStyles:
        if self._styles is None:
            style = self.get_component_rich_style
            self._styles = _RowStyles(
                style("fleet-table--header"),
                style("fleet-table--even-row"),
                style("fleet-table--odd-row"),
                style("fleet-table--cursor"),
            )
        return self._styles

    def _segments(self, cells: tuple[Text | str, ...], base: Style) -> list[Segment]:
        pad = " " * CELL_PAD
        segments: list[Segment] = []
        for (_, _, width), cell in zip(COLUMNS, cells, strict=True):
            if isinstance(cell, str):
                segments.append(Segment(pad + _fit(cell, width) + pad, base))
            elif not cell.spans:  # one style for all of it (what row_cells gives)
                style = base + self.app.console.get_style(cell.style)
                segments.append(Segment(pad + _fit(cell.plain, width) + pad, style))
            else:
                text = cell.copy()
                text.truncate(width, overflow="ellipsis", pad=True)
                segments.append(Segment(pad, base))
                segments.extend(Segment.apply_style(text.render(self.app.console), base))
                segments.append(Segment(pad, base))
        return segments

    def _strip(self, cells: tuple[Text | str, ...], base: Style) -> Strip:
        """One line of the table, as wide as the widget (the row's style to its right end)."""
        segments = self._segments(cells, base)
        if self._width > TABLE_WIDTH:
            segments.append(Segment(" " * (self._width - TABLE_WIDTH), base))
        return Strip(segments, self._width)

    def _render_row(self, i: int) -> Strip:
        sysid = self._order[i]
        strip = self._strips.get(sysid)
        if strip is None:
            styles = self._row_styles()
            base = styles.cursor if i == self.cursor_row else (styles.odd if i % 2 else styles.even)
            strip = self._strips[sysid] = self._strip(self._cells[sysid], base)
            self.rows_rendered[sysid] += 1
        return strip

    def render_line(self, y: int) -> Strip:
        self.lines_rendered += 1
        scroll_x, scroll_y = self.scroll_offset
        view_width = self.scrollable_content_region.width
        if max(view_width, TABLE_WIDTH) != self._width:  # resized, a scrollbar came or went
            self._width = max(view_width, TABLE_WIDTH)
            self._header = None
            self._strips.clear()
        if y == 0:
            if self._header is None:
                labels = tuple(label for _, label, _ in COLUMNS)
                self._header = self._strip(labels, self._row_styles().header)
            strip = self._header
        elif (i := y - 1 + scroll_y) < len(self._order):
            strip = self._render_row(i)
        else:
            return Strip.blank(view_width, self.rich_style)
        if scroll_x:
            strip = strip.crop(scroll_x, scroll_x + view_width)
        return strip


def main_screen(placeholder: str) -> ComposeResult:
    """The main screen's widgets, for the console and the watcher alike: fleet table, map
    beside the hunt panel, the one-line message area, the event log, the command line."""
    yield FleetTable(id="fleet")
    with Horizontal(id="middle"):
        yield MapView(id="map")
        yield HuntPanel(id="hunt")
    yield Static("", id="message")
    yield RichLog(id="log", markup=False, wrap=True, max_lines=2000)
    # no select-on-focus: a command the palette typed in must not vanish at the first key
    yield Input(placeholder=placeholder, id="cmdline", select_on_focus=False)
    yield Footer()


def _draw_obstacle(top: BrailleCanvas, side: BrailleCanvas, o: Obstacle, style: str) -> None:
    c = o.centre
    if o.kind == "cylinder":
        top.circle((c[0], c[1]), o.radius, style)
        side.rect((c[0] - o.radius, c[2]), (c[0] + o.radius, c[2] + o.height), style)
    elif o.kind == "sphere":
        top.circle((c[0], c[1]), o.radius, style)
        side.circle((c[0], c[2]), o.radius, style)
    else:
        h = o.half_extents
        top.rect((c[0] - h[0], c[1] - h[1]), (c[0] + h[0], c[1] + h[1]), style)
        side.rect((c[0] - h[0], c[2] - h[2]), (c[0] + h[0], c[2] + h[2]), style)


def draw_map(
    m: MapData, cols: int, top_rows: int, side_rows: int
) -> tuple[BrailleCanvas, BrailleCanvas]:
    """Top view (x east, y north) and side view (x east, z up) of the arena (pure)."""
    lo, hi = m.lower, m.upper
    txl, tyl = fit_limits((lo[0], lo[1]), (hi[0], hi[1]), cols, top_rows)
    sxl, szl = fit_limits((lo[0], lo[2]), (hi[0], hi[2]), cols, side_rows)
    top = BrailleCanvas(cols, top_rows, txl, tyl)
    side = BrailleCanvas(cols, side_rows, sxl, szl)
    top.rect((lo[0], lo[1]), (hi[0], hi[1]), "grey30")
    side.rect((lo[0], lo[2]), (hi[0], hi[2]), "grey30")
    for o in m.obstacles:
        _draw_obstacle(top, side, o, "grey62")
    for trail in m.trails.values():
        for p in trail:
            top.point(p[0], p[1], "green4")
            side.point(p[0], p[2], "green4")
    for path in m.paths.values():
        top.polyline(path[:, [0, 1]], "dodger_blue2")
        side.polyline(path[:, [0, 2]], "dodger_blue2")
    for p in m.target_trail:
        top.point(p[0], p[1], "red3")
        side.point(p[0], p[2], "red3")
    for v in m.vertices.values():
        if np.all(np.isfinite(v)):
            top.label(v[0], v[1], "+", "yellow")
            side.label(v[0], v[2], "+", "yellow")
    if m.target is not None:
        top.label(m.target[0], m.target[1], "X", "bold red")
        side.label(m.target[0], m.target[2], "X", "bold red")
    for s, p in sorted(m.hunters.items()):
        top.label(p[0], p[1], str(s), "bold bright_green")
        side.label(p[0], p[2], str(s), "bold bright_green")
    return top, side


class MapView(Static):
    """The arena from above and from the south, braille resolution, axes in metres."""

    def __init__(self, **kwargs) -> None:
        super().__init__("", **kwargs)
        self.data: MapData | None = None
        self._drawn: tuple[tuple[int, int], Text] | None = None  # (size, text) last drawn

    def show(self, data: MapData) -> None:
        """Draw ``data``; the screen is refreshed only when a dot or a label changed (a
        terminal redraw of the map costs the GCS loop more than drawing it here)."""
        self.data = data
        size = (self.size.width, self.size.height)
        text = self._draw(*size)
        if self._drawn is not None and self._drawn[0] == size and _same(self._drawn[1], text):
            return
        self._drawn = (size, text)
        self.refresh()

    def render(self) -> Text:
        if self.data is None:
            return Text("connecting ...", style="dim")
        size = (self.size.width, self.size.height)
        if self._drawn is None or self._drawn[0] != size:
            self._drawn = (size, self._draw(*size))
        return self._drawn[1]

    def _draw(self, w: int, h: int) -> Text:
        if self.data is None:
            return Text("connecting ...", style="dim")
        margin = 6
        cols = max((w - 2 * margin - 3) // 2, 8)
        rows = max(h - 4, 4)
        m = self.data
        aspect_side = (m.upper[2] - m.lower[2]) / max(m.upper[0] - m.lower[0], 1e-9)
        top, side = draw_map(m, cols, rows, max(min(rows, int(cols * aspect_side / 2) + 1), 4))
        a = axes_rows(top, "top view (x east, y north)", "x", "y", margin)
        b = axes_rows(side, "side view (x east, z up)", "x", "z", margin)
        width_a = cols + margin + 2
        lines = []
        for i in range(max(len(a), len(b))):
            row = a[i].copy() if i < len(a) else Text("")
            row.pad_right(width_a - row.cell_len)
            if i < len(b):
                row.append_text(b[i])
            lines.append(row)
        return Text("\n").join(lines)


def _same(a: Text, b: Text) -> bool:
    return a.plain == b.plain and a.spans == b.spans


def hunt_text(h: HuntInfo) -> Text:
    """The hunt panel's lines (pure, for tests)."""
    phase_style = {
        "captured": "bold green",
        "hunt": "bold yellow",
        "idle": "dim",
        "landed": "green",
    }.get(h.phase, "bold cyan")
    t = Text()

    def line(label: str, value: str | Text, style: str = "") -> None:
        t.append(f"{label:<15}", style="dim")
        if isinstance(value, Text):
            t.append_text(value)
        else:
            t.append(value, style=style)
        t.append("\n")

    line("phase", h.phase, phase_style)
    line("strategy", h.strategy)
    line("control", h.control)
    line("clock", f"{h.t:.2f} s")
    line("hunt time", "-" if h.elapsed_s is None else f"{h.elapsed_s:.2f} s")
    cap = f"{h.within}/{h.hunters} within {h.capture_radius:g} m"
    if h.hold_s is not None:
        cap += f", held {h.hold_s:.1f} s"
    line("capture", cap)
    line(
        "captured in",
        "-" if h.captured_in_s is None else f"{h.captured_in_s:.2f} s",
        "bold green" if h.captured_in_s is not None else "",
    )
    line("path so far", f"{h.path_m:.2f} m")
    line("min separation", _num(h.min_separation_m) + (" m" if h.min_separation_m else ""))
    pic = h.picture
    age = "-" if pic.age_s is None else f"{pic.age_s:.2f} s"
    if pic.stale:
        line("picture", Text(f"{age} stale {pic.reason}".strip(), style="bold red"))
    else:
        line("picture", f"{age} fresh")
    return t


class HuntPanel(Static):
    _shown: Text | None = None

    def show(self, info: HuntInfo) -> None:
        text = hunt_text(info)
        if self._shown is None or not _same(self._shown, text):
            self._shown = text
            # its size is fixed by the layout (a column 44 wide, the middle's height): no
            # layout pass, which costs a whole screen's (3/4 of the UI's CPU at 20 vehicles)
            self.update(text, layout=False)
