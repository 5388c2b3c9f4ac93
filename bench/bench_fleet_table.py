"""Fleet-table micro-benchmark: what one redraw of the console's fleet table costs, textual's
DataTable (the console's table before, kept here as ``DataTableFleetTable``) against the
line-API ``FleetTable`` of mission.console.widgets, side by side in one run.

    python bench/bench_fleet_table.py [--vehicles 20] [--frames 150] [--rounds 3] [--json]

The load, "flying fleet": N vehicles (sysids 1..N) each flying its own circle (radius 3 m,
1.2-2.1 m/s, climbing and sinking), seen at the GCS's view rate (10 Hz, one frame = 0.1 s of
flight): every frame changes nearly every row's position, speed and distance to its vertex,
now and then a heartbeat age or a battery percentage; vehicle 3 loses its link for a while,
vehicle 7 gets a low-battery warning. The same frames for both tables.

Each table sits alone in a headless App (140 x 45, the console's ``#fleet`` CSS: at most
14 lines, so 13 of 20 rows in view, a scrollbar), focused, the cursor on the first row.
Per frame: ``show(rows)`` then the screen refresh (``pilot.pause(0)``: the pending messages
processed, then the screen's update, which its 60 Hz timer would run), timed in wall ms and
in CPU ms of the process. Headless textual writes nothing to a terminal; here every screen
update is also turned into the escape sequences a terminal would be sent (App._display's
work), so that cost counts too, and its size is reported (bytes per frame). Rounds
alternate the tables; the first frames of each round are a warm-up, not counted. "pause
alone" is the same loop with no show(): what the measuring itself costs.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path
from typing import cast

import numpy as np
from rich.text import Text
from textual.app import App, ComposeResult
from textual.widgets import DataTable

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mission.console.state import VehicleRow  # noqa: E402
from mission.console.widgets import COLUMNS, FleetTable, row_cells  # noqa: E402

SIZE = (140, 45)
FRAME_S = 0.1  # the GCS publishes views at 10 Hz
WARMUP = 10


class DataTableFleetTable(DataTable):
    """The console's fleet table before the line-API one (mission/console/widgets.py, as it
    was): a DataTable row per vehicle, keyed by sysid; cells updated only when they change."""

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


TABLES = {"DataTable (old)": DataTableFleetTable, "line API (new)": FleetTable}


def flying_fleet(n: int, frames: int, seed: int = 1) -> list[tuple[VehicleRow, ...]]:
    """The "flying fleet" load: ``frames`` views of ``n`` vehicles, one every FRAME_S."""
    rng = np.random.default_rng(seed)
    centres = np.array([[-9.0 + 3.0 * (i % 7), -9.0 + 3.0 * (i // 7), 6.0] for i in range(n)])
    omega = rng.uniform(0.4, 0.7, n) * rng.choice([-1.0, 1.0], n)  # rad/s on a 3 m circle
    phase = rng.uniform(0.0, 2 * math.pi, n)
    hb_phase = rng.uniform(0.0, 1.0, n)
    views = []
    for k in range(frames):
        t = k * FRAME_S
        a = phase + omega * t
        pos = centres + np.stack(
            [3.0 * np.cos(a), 3.0 * np.sin(a), 1.5 * np.sin(0.3 * t + phase)], axis=1
        )
        speed = 3.0 * np.abs(omega) + rng.normal(0.0, 0.05, n)
        rows = []
        for i in range(n):
            sysid = i + 1
            lost = sysid == 3 and 40 <= k % 120 < 60
            battery = max(0.0, 0.95 - 0.0004 * k - 0.01 * i)
            warnings = ("low battery",) if sysid == 7 and k >= 30 else ()
            if lost:
                warnings = ("link lost",)
            rows.append(
                VehicleRow(
                    sysid=sysid,
                    link="LOST" if lost else "ok",
                    heartbeat_age_s=(t + hb_phase[i]) % 1.0 + (2.0 if lost else 0.0),
                    mode="Offboard",
                    armed=True,
                    landed="in_air",
                    position=pos[i].copy(),
                    speed=float(speed[i]),
                    battery=battery,
                    vertex_distance=float(np.linalg.norm(pos[i] - centres[i])),
                    downwash_s=0.1 * (k // 50) if i % 4 == 0 else 0.0,
                    warnings=warnings,
                    in_air=True,
                )
            )
        views.append(tuple(rows))
    return views


class TableApp(App):
    CSS = "#fleet { height: auto; max-height: 14; }"  # as the console's

    def __init__(self, table: type) -> None:
        super().__init__()
        self.table_cls = table
        self.sent = 0  # bytes of terminal output rendered

    def compose(self) -> ComposeResult:
        yield self.table_cls(id="fleet")

    def count_terminal_output(self) -> None:
        """Render every screen update to what a terminal would be sent (headless skips it)."""
        from textual._compositor import CompositorUpdate

        display = self._display

        def _display(screen, renderable) -> None:
            display(screen, renderable)
            if isinstance(renderable, CompositorUpdate):
                self.sent += len(renderable.render_segments(self.console).encode())

        self._display = _display  # type: ignore[method-assign]


async def measure(table: type | None, views: list[tuple[VehicleRow, ...]]) -> dict:
    """One round: every view shown once (``table`` None: no table, pause alone)."""
    app = TableApp(table or FleetTable)
    wall, cpu, sent, stale, rendered0 = [], [], [], 0, 0
    async with app.run_test(headless=True, size=SIZE) as pilot:
        widget = cast(FleetTable | DataTableFleetTable, app.query_one("#fleet"))
        widget.show(views[0])
        widget.focus()
        await pilot.pause()
        app.count_terminal_output()
        renders = getattr(widget, "rows_rendered", None)  # the line-API table counts them
        for k, rows in enumerate(views[1:]):
            if k == WARMUP and renders is not None:
                rendered0 = sum(renders.values())
            sent0 = app.sent
            w0, c0 = time.perf_counter(), time.process_time()
            if table is not None:
                widget.show(rows)
            await pilot.pause(0)
            if table is not None and app.sent == sent0:  # not painted yet: once more
                stale += 1
                await pilot.pause(0)
            w1, c1 = time.perf_counter(), time.process_time()
            if k >= WARMUP:
                wall.append(1e3 * (w1 - w0))
                cpu.append(1e3 * (c1 - c0))
                sent.append(app.sent - sent0)
        return {
            "wall_ms": wall,
            "cpu_ms": cpu,
            "bytes": sent,
            "stale_frames": stale,
            "rows_rendered": None if renders is None else sum(renders.values()) - rendered0,
        }


def percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, max(0, math.ceil(q / 100.0 * len(s)) - 1))]


async def run(n: int, frames: int, rounds: int) -> dict[str, dict]:
    views = flying_fleet(n, frames + 1)
    pooled: dict[str, dict] = {}
    for _ in range(rounds):
        for name, table in (*TABLES.items(), ("pause alone", None)):
            r = await measure(table, views)
            p = pooled.setdefault(
                name, {"wall_ms": [], "cpu_ms": [], "bytes": [], "stale": 0, "rows_rendered": 0}
            )
            p["wall_ms"] += r["wall_ms"]
            p["cpu_ms"] += r["cpu_ms"]
            p["bytes"] += r["bytes"]
            p["stale"] += r["stale_frames"]
            p["rows_rendered"] += r["rows_rendered"] or 0
    summary = {}
    for name, p in pooled.items():
        summary[name] = {
            "frames": len(p["wall_ms"]),
            "wall_median_ms": statistics.median(p["wall_ms"]),
            "wall_p90_ms": percentile(p["wall_ms"], 90),
            "cpu_median_ms": statistics.median(p["cpu_ms"]),
            "cpu_p90_ms": percentile(p["cpu_ms"], 90),
            "bytes_per_frame": statistics.median(p["bytes"]),
            "stale_frames": p["stale"],
            "rows_rendered_per_frame": (
                p["rows_rendered"] / len(p["wall_ms"]) if name == "line API (new)" else None
            ),
        }
    return summary


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicles", type=int, default=20)
    ap.add_argument("--frames", type=int, default=150, help="frames per round and table")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    load = os.getloadavg()
    summary = asyncio.run(run(args.vehicles, args.frames, args.rounds))
    if args.json:
        print(
            json.dumps(
                {"load_average": load, "vehicles": args.vehicles, "tables": summary}, indent=2
            )
        )
        return 0
    print(
        f'fleet table, {args.vehicles} vehicles "flying fleet", {args.frames} frames x '
        f"{args.rounds} rounds per table ({WARMUP} warm-up each), {SIZE[0]}x{SIZE[1]} headless; "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, "
        f"{os.cpu_count()} cores"
    )
    print(
        f"{'table':<16} {'wall median':>11} {'p90':>7} {'CPU median':>11} {'p90':>7} "
        f"{'bytes/frame':>12} {'rows/frame':>10}"
    )
    for name, s in summary.items():
        rows = s["rows_rendered_per_frame"]
        print(
            f"{name:<16} {s['wall_median_ms']:9.2f}ms {s['wall_p90_ms']:5.2f}ms "
            f"{s['cpu_median_ms']:9.2f}ms {s['cpu_p90_ms']:5.2f}ms {s['bytes_per_frame']:12.0f} "
            f"{'-' if rows is None else f'{rows:.1f}':>10}"
        )
    stale = {k: s["stale_frames"] for k, s in summary.items() if s["stale_frames"]}
    if stale:
        print(f"frames not painted by the first pause (paused twice): {stale}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
