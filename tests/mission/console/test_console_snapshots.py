"""Snapshots (pytest-textual-snapshot) of the main screen and the detail view.

Deterministic: in-process, the scenario's fixed seed, no idle clock (simulation time passes
only while the mission flies), taken after `start` has flown fig5 to capture; the
vehicles hold where the hunt left them. Update with ``--snapshot-update`` after a change
that is meant, and look at the SVG first.
"""

from __future__ import annotations

from pathlib import Path

from tests.mission.console.conftest import SIZE, inprocess_app, type_command, wait_for

ROOT = Path(__file__).resolve().parents[3]


def _captured_app(tmp_path):
    app = inprocess_app(tmp_path, idle_clock=False)

    async def fly(pilot) -> None:
        await wait_for(pilot, app.ready.is_set, 10, "the backend")
        await type_command(pilot, "start")
        await wait_for(pilot, lambda: app.session.phase == "captured" and not app.session.busy,
                       60, "captured")
        await pilot.pause(0.3)  # one more redraw of everything

    return app, fly


def test_main_screen_after_capture(snap_compare, tmp_path):
    app, fly = _captured_app(tmp_path)
    assert snap_compare(app, terminal_size=SIZE, run_before=fly)


def test_detail_view_with_a_parameter_read(snap_compare, tmp_path):
    app, fly = _captured_app(tmp_path)

    async def detail(pilot) -> None:
        await fly(pilot)
        await type_command(pilot, "detail 3")
        await wait_for(pilot, lambda: type(app.screen).__name__ == "DetailScreen", 10)
        line = app.screen.query_one("#param-line")
        line.cursor_blink = False  # a blinking cursor is not content
        line.value = "MPC_XY_VEL_MAX"
        await line.action_submit()
        log = app.screen.query_one("#param-log")
        await wait_for(pilot, lambda: len(log.lines) > 0, 10, "the value")
        await pilot.pause(0.3)

    assert snap_compare(app, terminal_size=SIZE, run_before=detail)


def test_the_readme_shows_the_current_main_screen():
    # docs/console.svg is the README's picture of the console: the snapshot above, so an
    # intended change of the screen (--snapshot-update) is seen there too
    snapshot = Path(__file__).parent / "__snapshots__" / Path(__file__).stem
    shown = (ROOT / "docs" / "console.svg").read_bytes()
    assert shown == (snapshot / "test_main_screen_after_capture.svg").read_bytes(), (
        "docs/console.svg differs from the main-screen snapshot: copy the snapshot there"
    )
