"""The console's ground station off the UI's loop: in a thread (GcsThread, in-process runs)
or in a process of its own (GcsProcess, MAVLink runs). Views come out as snapshots,
commands go in and their outcomes come back; a crash or a dead GCS is told, never a hang;
a stop closes the backend."""

from __future__ import annotations

import asyncio
import math
import os
import signal
from pathlib import Path

import pytest

from mission.console.commands import parse
from mission.console.session import GcsDown, GcsProcess
from mission.run import RunOptions
from mission.scenario import find_scenario, load_scenario
from tests.mission.console.conftest import SIZE, inprocess_app, wait_for

pytestmark = pytest.mark.timeout(120)


async def test_the_session_runs_on_its_own_loop_in_its_own_thread(tmp_path):
    app = inprocess_app(tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, app.ready.is_set, 10, "the backend")
        ui_loop = asyncio.get_running_loop()
        assert app.gcs.thread.is_alive()
        assert app.gcs.loop is not ui_loop
        clock = app.session._clock  # the idle clock: a task of the GCS's loop
        assert clock is not None and clock.get_loop() is app.gcs.loop
        seq = app.gcs.seq
        # the UI shows the views the GCS publishes
        await wait_for(pilot, lambda: app._shown_seq >= seq + 3, 10, "views shown")
        await pilot.press("q")  # nothing in the air: no question
        await wait_for(pilot, lambda: app.session.closed, 30, "closed")
    assert not app.gcs.thread.is_alive()  # ended with the console
    assert app.return_code == 0


async def test_a_crash_in_the_gcs_thread_is_shown_and_the_console_quits(tmp_path):
    app = inprocess_app(tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, app.ready.is_set, 10, "the backend")

        def broken_view():
            raise ZeroDivisionError("a bug in the view")

        app.session.view = broken_view  # the publisher's next look raises
        await wait_for(pilot, lambda: not app.is_running, 30, "the console quits")
    assert app.return_code == 3
    assert app.messages[-1] == ("the ground station crashed: ZeroDivisionError: a bug in the "
                                "view; the console quits")
    assert any("the ground station crashed" in x.text for x in app.event_log.lines)
    assert app.session.closed  # the thread closed the backend before it ended
    assert not app.gcs.thread.is_alive()
    with pytest.raises(GcsDown, match="ZeroDivisionError"):
        await app.gcs.call("any_in_air")  # a command now is refused at once, never a hang


def _inprocess_process(tmp_path: Path) -> GcsProcess:
    scenario = load_scenario(find_scenario("fig5"))
    return GcsProcess(scenario, RunOptions(out_dir=tmp_path, mode="inprocess", plots=False))


async def _until(condition, timeout: float = 60.0) -> None:
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not condition():
        assert loop.time() < end, "timed out"
        await asyncio.sleep(0.02)


def _break_view(session) -> None:  # runs in the GCS process
    def broken():
        raise ZeroDivisionError("a bug in the view")

    session.view = broken


async def test_gcs_process_publishes_views_and_carries_commands(tmp_path):
    gcs = _inprocess_process(tmp_path)
    told: list[BaseException | None] = []
    gcs.on_stop = told.append
    gcs.start()
    try:
        await gcs.call("open", None, pace=math.inf)
        await _until(lambda: gcs.seq > 0)
        assert gcs.status.opened and not gcs.status.closed and gcs.status.phase == "idle"
        assert [r.sysid for r in gcs.view.rows] == [1, 2, 3, 4]
        assert await gcs.call("any_in_air") is False
        await gcs.call("run", parse("arm 2", (1, 2, 3, 4)), None)
        lines = [text for text, _ in gcs.take_lines()]
        assert any(x.endswith("vehicle 2: arm -> ACCEPTED") for x in lines), lines
        await _until(lambda: next(r for r in gcs.view.rows if r.sysid == 2).armed)
        with pytest.raises(ValueError, match="not a session call"):
            await gcs.call("close")  # only the console's verbs cross
    finally:
        await gcs.aclose()
    assert gcs.proc.returncode == 0 and gcs.error is None and told == [None]
    assert gcs.status.closed
    with pytest.raises(GcsDown):
        await gcs.call("any_in_air")


async def test_gcs_process_crash_is_told_and_it_closes_its_backend(tmp_path):
    gcs = _inprocess_process(tmp_path)
    told: list[BaseException | None] = []
    gcs.on_stop = told.append
    gcs.start()
    try:
        await gcs.call("open", None, pace=math.inf)
        await gcs.call(_break_view)
        await _until(lambda: bool(told))
    finally:
        await gcs.aclose()
    assert "ZeroDivisionError: a bug in the view" in str(told[0])
    assert gcs.status.closed  # closed before it said goodbye
    assert gcs.proc.returncode == 3
    assert any("the ground station crashed" in text for text, _ in gcs.take_lines())


async def test_a_killed_gcs_process_fails_the_pending_call_instead_of_hanging(tmp_path):
    gcs = _inprocess_process(tmp_path)
    told: list[BaseException | None] = []
    gcs.on_stop = told.append
    gcs.start()
    try:
        await gcs.call("open", None, pace=math.inf)
        pending = asyncio.ensure_future(gcs.call(asyncio_forever))
        await _until(lambda: gcs.seq > 0)
        os.kill(gcs.proc.pid, signal.SIGKILL)
        with pytest.raises(GcsDown, match="exited"):
            await pending
    finally:
        await gcs.aclose()
    assert gcs.proc.returncode == -signal.SIGKILL and len(told) == 1


async def asyncio_forever(session) -> None:  # runs in the GCS process
    await asyncio.Event().wait()
