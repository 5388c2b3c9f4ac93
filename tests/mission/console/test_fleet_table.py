"""The fleet table (line API): cursor and selection, what a change re-renders, scrolling to
rows beyond its 14 lines, the styles of row_cells on screen. In the console's own layout
(main_screen with the console's CSS), no backend."""

from __future__ import annotations

import dataclasses
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import numpy as np
from textual.app import App, ComposeResult
from textual.pilot import Pilot

from mission.console.app import ConsoleApp
from mission.console.state import VehicleRow
from mission.console.widgets import FleetTable, main_screen
from tests.mission.console.conftest import SIZE


def fleet(n: int, k: int = 0) -> tuple[VehicleRow, ...]:
    """n vehicles in the air at frame k; vehicle 2 has lost its link, 3 has a warning."""
    return tuple(
        VehicleRow(
            sysid=s,
            link="LOST" if s == 2 else "ok",
            heartbeat_age_s=0.3,
            mode="Offboard",
            armed=s != 4,
            landed="in_air",
            position=np.array([float(s) + 0.5 * k, -float(s), 5.0]),
            speed=1.0 + 0.1 * k,
            battery=0.8,
            vertex_distance=2.0,
            downwash_s=0.0,
            warnings=("low battery",) if s == 3 else (),
            in_air=True,
        )
        for s in range(1, n + 1)
    )


class TableApp(App):
    CSS = ConsoleApp.CSS

    def compose(self) -> ComposeResult:
        yield from main_screen("")


def screen_line(table: FleetTable, y: int) -> str:
    return table.render_line(y).text


@asynccontextmanager
async def shown(n: int) -> AsyncIterator[tuple[App, Pilot, FleetTable]]:
    """The console's layout, n vehicles in the table, the table focused."""
    app = TableApp()
    async with app.run_test(size=SIZE) as pilot:
        table = app.query_one(FleetTable)
        table.show(fleet(n))
        table.focus()
        await pilot.pause()
        yield app, pilot, table


async def test_cursor_keys_move_the_selection():
    async with shown(4) as (app, pilot, table):
        assert table.selected_sysid == 1  # the cursor starts on the first row
        await pilot.press("down")
        assert table.selected_sysid == 2
        await pilot.press("down", "down", "down", "down")  # stops at the last row
        assert table.selected_sysid == 4 and table.cursor_row == 3
        await pilot.press("up")
        assert table.selected_sysid == 3
        await pilot.press("home")
        assert table.selected_sysid == 1
        await pilot.press("up")
        assert table.selected_sysid == 1
        await pilot.press("end")
        assert table.selected_sysid == 4
        await pilot.click(FleetTable, offset=(5, 2))  # line 2: the second row (1: header)
        assert table.selected_sysid == 2


async def test_empty_table_selects_nothing():
    app = TableApp()
    async with app.run_test(size=SIZE) as pilot:
        table = app.query_one(FleetTable)
        await pilot.press("down")
        assert table.selected_sysid is None and table.row_count == 0
        assert table.size.height == 1  # the header alone


async def test_a_change_re_renders_only_its_row():
    async with shown(20) as (app, pilot, table):
        await pilot.pause()
        table.rows_rendered.clear()
        table.lines_rendered = 0

        table.show(fleet(20))  # nothing changed: nothing rendered
        await pilot.pause()
        assert sum(table.rows_rendered.values()) == 0 and table.lines_rendered == 0

        rows = list(fleet(20))
        rows[4] = dataclasses.replace(rows[4], mode="Hold")  # vehicle 5
        table.show(tuple(rows))
        await pilot.pause()
        assert dict(table.rows_rendered) == {5: 1}
        assert table.lines_rendered == 1  # the screen repainted that line alone
        assert str(table.get_cell(5, "mode")) == "Hold"
        assert "Hold" in screen_line(table, 5)  # (a render_line call: counted)

        table.lines_rendered = 0
        rows[6] = dataclasses.replace(rows[6], speed=3.0, armed=False)  # vehicle 7
        rows[7] = dataclasses.replace(rows[7], position=np.array([1.0, 2.0, 3.0]))  # 8
        table.show(tuple(rows))
        await pilot.pause()
        assert dict(table.rows_rendered) == {5: 1, 7: 1, 8: 1}
        assert table.lines_rendered == 2

        table.rows_rendered.clear()
        table.lines_rendered = 0
        await pilot.press("down")  # the cursor leaves row 1 for row 2: those two
        await pilot.pause()
        assert dict(table.rows_rendered) == {1: 1, 2: 1}
        assert table.lines_rendered == 2

        table.rows_rendered.clear()
        rows[18] = dataclasses.replace(rows[18], mode="Land")  # 19: out of view
        table.show(tuple(rows))
        await pilot.pause()
        assert sum(table.rows_rendered.values()) == 0  # rendered when scrolled to
        assert str(table.get_cell(19, "mode")) == "Land"


async def test_rows_beyond_the_visible_height_are_reachable():
    async with shown(20) as (app, pilot, table):
        assert table.size.height == 14  # the console's max-height: header and 13 rows
        assert table.show_vertical_scrollbar
        assert screen_line(table, 13).split()[0] == "13"
        for _ in range(19):
            await pilot.press("down")
        await pilot.pause()
        assert table.selected_sysid == 20
        assert table.scroll_offset.y == 7  # rows 8..20 in view, the cursor on the last line
        assert screen_line(table, 0).split()[:3] == ["ID", "link", "hb"]  # header stays
        assert screen_line(table, 1).split()[0] == "8"
        assert screen_line(table, 13).split()[0] == "20"
        assert "Land" not in screen_line(table, 12)
        rows = list(fleet(20))
        rows[18] = dataclasses.replace(rows[18], mode="Land")
        table.show(tuple(rows))
        await pilot.pause()
        assert "Land" in screen_line(table, 12)  # vehicle 19, now in view
        await pilot.press("pageup")
        assert table.selected_sysid == 7 and table.scroll_offset.y == 6
        await pilot.press("home")
        await pilot.pause()
        assert table.selected_sysid == 1 and table.scroll_offset.y == 0
        assert screen_line(table, 1).split()[0] == "1"
        await pilot.press("pagedown")
        assert table.selected_sysid == 14 and table.scroll_offset.y == 1


async def test_cells_keep_their_styles_rows_their_stripes_and_the_cursor():
    async with shown(6) as (app, pilot, table):

        def segment(y: int, text: str):
            return next(s for s in table.render_line(y) if text in s.text)

        def background(y: int):
            return segment(y, " ").style.bgcolor

        lost = segment(2, "LOST").style  # vehicle 2
        assert lost.color is not None and lost.color.name == "red" and lost.bold
        ok = segment(3, "ok").style
        assert ok.color is not None and ok.color.name == "green"
        armed = segment(1, "yes").style
        assert armed.color is not None and armed.color.name == "yellow" and armed.bold
        warning = segment(3, "low battery").style
        assert warning.color is not None and warning.color.name == "red" and warning.bold
        assert background(2) != background(3)  # zebra stripes
        assert background(2) == background(4)
        cursor = background(1)
        assert cursor not in (background(2), background(3))

        def on_screen(y: int):  # the table is the screen's top; its right end
            return app.screen.get_style_at(SIZE[0] - 1, y).bgcolor

        assert [on_screen(y) for y in (1, 2, 3)] == [cursor, background(2), background(3)]
        await pilot.press("down")
        await pilot.pause()
        assert background(2) == cursor and background(1) == background(3)
        assert [on_screen(y) for y in (1, 2, 3)] == [background(3), cursor, background(3)]
        header = segment(0, "ID").style
        assert header.bold and header.bgcolor not in (background(2), background(3), cursor)
        assert [str(c) for c in table.get_row(2)][:4] == ["2", "LOST", "0", "Offboard"]
