"""Helpers for the console's pilot tests: an in-process console and commands typed in it."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

from mission.console.app import ConsoleApp
from mission.run import RunOptions
from mission.scenario import find_scenario, load_scenario

SIZE = (140, 45)


def inprocess_app(tmp_path: Path, name: str = "fig5", **kwargs) -> ConsoleApp:
    scenario = load_scenario(find_scenario(name))
    options = RunOptions(out_dir=tmp_path / "run", mode="inprocess", plots=False)
    kwargs.setdefault("pace", math.inf)
    return ConsoleApp(scenario, options, **kwargs)


async def type_command(pilot, text: str, keys: bool = False) -> None:
    """Open the command line, enter ``text`` and submit it. ``keys``: press `:` and Enter
    as an operator does (pilot key presses wait for an idle app, which a console with a
    running clock seldom is: slow, so most tests submit the line directly)."""
    app = pilot.app
    line = app.query_one("#cmdline")
    if keys:
        await pilot.press("colon")
        assert line.has_focus
        line.value = text
        await pilot.press("enter")
    else:
        app.action_command_line()
        line.value = text
        await line.action_submit()
    await pilot.pause()


async def wait_for(pilot, condition, timeout: float = 60.0, what: str = "") -> None:
    """Until condition() holds (checked between redraws); fails after timeout wall s."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not condition():
        if loop.time() > end:
            raise AssertionError(f"timed out waiting for {what or condition}")
        await pilot.pause(0.05)


def log_lines(app) -> list[str]:
    return [line.text for line in app.query_one("#log").lines]
