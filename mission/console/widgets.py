"""The console's widgets: fleet table, map (top and side view), hunt panel.

They draw a :class:`~mission.console.state.ConsoleView`; none of them talks to a backend.
"""

from __future__ import annotations

import numpy as np
from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.widgets import DataTable, Footer, Input, RichLog, Static

from mission.console.canvas import BrailleCanvas, axes_rows, fit_limits
from mission.console.state import HuntInfo, MapData, VehicleRow
from protocol.payloads import Obstacle

COLUMNS = (  # key, label, width (None: the content's)
    ("id", "ID", 3), ("link", "link", 4), ("hb", "hb s", 5), ("mode", "mode", 9),
    ("armed", "armed", 5), ("landed", "landed", 9), ("pos", "x, y, z (m)", 20),
    ("speed", "m/s", 5), ("batt", "batt", 4), ("vertex", "to vertex", 9),
    ("downwash", "downwash s", 10), ("warn", "warnings", 24),
)


def _num(x: float | None, fmt: str = ".2f") -> str:
    return "-" if x is None or not np.isfinite(x) else format(x, fmt)


def row_cells(r: VehicleRow) -> tuple[Text | str, ...]:
    """The fleet-table cells of one vehicle (pure, for tests)."""
    link = Text(r.link, style="green" if r.link == "ok" else "bold red")
    # decimetres and 0.1 m/s: finer is estimator noise, and every changed cell costs a
    # table redraw on the GCS's loop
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


class FleetTable(DataTable):
    """A row per vehicle, keyed by sysid; cells are updated only when they change."""

    def on_mount(self) -> None:
        self.cursor_type = "row"
        self.zebra_stripes = True
        for key, label, width in COLUMNS:
            self.add_column(label, key=key, width=width)
        self._cells: dict[int, tuple] = {}

    @property
    def selected_sysid(self) -> int | None:
        if self.row_count == 0:
            return None
        try:
            key = self.coordinate_to_cell_key(self.cursor_coordinate).row_key
        except Exception:
            return None
        return int(key.value) if key.value is not None else None

    def show(self, rows: tuple[VehicleRow, ...]) -> None:
        for r in rows:
            cells = row_cells(r)
            old = self._cells.get(r.sysid)
            if old is None:
                self.add_row(*cells, key=str(r.sysid))
            else:
                for (key, _, _), new, was in zip(COLUMNS, cells, old, strict=True):
                    if str(new) != str(was) or (
                        isinstance(new, Text) and isinstance(was, Text) and new.style != was.style
                    ):
                        self.update_cell(str(r.sysid), key, new)
            self._cells[r.sysid] = cells


def main_screen(placeholder: str) -> ComposeResult:
    """The main screen's widgets, for the console and the watcher alike: fleet table, map
    beside the hunt panel, the one-line message area, the event log, the command line."""
    yield FleetTable(id="fleet")
    with Horizontal(id="middle"):
        yield MapView(id="map")
        yield HuntPanel(id="hunt")
    yield Static("", id="message")
    yield RichLog(id="log", markup=False, wrap=True, max_lines=2000)
    yield Input(placeholder=placeholder, id="cmdline")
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


def draw_map(m: MapData, cols: int, top_rows: int, side_rows: int) -> tuple[
    BrailleCanvas, BrailleCanvas
]:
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
    phase_style = {"captured": "bold green", "hunt": "bold yellow", "idle": "dim",
                   "landed": "green"}.get(h.phase, "bold cyan")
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
    line("captured in", "-" if h.captured_in_s is None else f"{h.captured_in_s:.2f} s",
         "bold green" if h.captured_in_s is not None else "")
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
