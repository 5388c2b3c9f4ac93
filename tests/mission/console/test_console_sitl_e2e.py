"""The console against real vehicle processes (SITL: router, world and one emulated PX4 per
hunter over MAVLink/UDP and zenoh on 127.0.0.1): `start` flies fig5 to capture, a vehicle
killed mid-hunt is shown lost within 3.5 s while the others capture, `land all` lands them
disarmed, `target` moves the world's target, quitting leaves no process behind
and writes the run folder. The console's ground station runs in a process of its own (the
console shows what it publishes)."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import pytest

from mission.console.app import ConsoleApp
from mission.console.widgets import FleetTable
from mission.run import RunOptions
from mission.scenario import find_scenario, load_scenario
from tests.mission.console.conftest import SIZE, log_lines, type_command, wait_for

pytestmark = pytest.mark.timeout(240)


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state not in ("Z", "X")  # a zombie is gone, only not yet reaped


def _vehicle_pid(pids: tuple[int, ...], instance: int) -> int:
    for pid in pids:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        if b"vehicle_emulator" in argv and argv[argv.index(b"--instance") + 1] == str(
            instance
        ).encode():
            return pid
    raise AssertionError(f"no vehicle process of instance {instance} among {pids}")


async def test_sitl_console_start_captures_fig5_then_land_all(tmp_path):
    scenario = load_scenario(find_scenario("fig5"))  # speed 4, as the scenario has
    app = ConsoleApp(scenario, RunOptions(out_dir=tmp_path, mode="sitl", plots=False))
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, lambda: app.ready.is_set() or not app.is_running, 60, "vehicles")
        assert app.ready.is_set(), log_lines(app)
        assert app.session is None  # the GCS is another process: the console sees its views
        gcs = app.gcs
        children = gcs.status.pids
        assert len(children) >= 5  # world + 4 vehicles
        assert all(_alive(p) for p in (gcs.proc.pid, *children))
        await wait_for(pilot, lambda: app.last_view is not None
                       and all(r.link == "ok" and r.position is not None
                               for r in app.last_view.rows), 30, "telemetry")
        assert gcs.status.phase == "idle"
        assert {r.mode for r in app.last_view.rows} == {"Hold"}

        await type_command(pilot, "start")
        await wait_for(pilot, lambda: app.last_view.hunt.phase == "hunt", 120, "hunting")
        # vehicle 4's process dies mid-hunt: its row says lost within 3.5 s (wall), the
        # other three hunt on and capture
        os.kill(_vehicle_pid(children, 3), signal.SIGKILL)
        killed = time.monotonic()
        await wait_for(pilot, lambda: str(app.query_one(FleetTable).get_cell("4", "link"))
                       == "LOST", 10, "vehicle 4 lost")
        assert time.monotonic() - killed < 3.5
        await wait_for(pilot, lambda: gcs.status.phase == "captured" and not gcs.status.busy
                       and app.last_view.hunt.phase == "captured", 150, "captured, shown")
        view = app.last_view
        assert view.hunt.within == 3, view.hunt
        assert view.hunt.captured_in_s is not None and view.hunt.captured_in_s < 40.0
        assert 14.0 < view.hunt.path_m < 40.0  # three hunters: 3/4 of the 24 m bound and up
        assert any("captured in" in x for x in log_lines(app))

        await type_command(pilot, "land all")
        await wait_for(pilot, lambda: gcs.status.phase == "landed"
                       and app.last_view.hunt.phase == "landed", 90, "landed, shown")
        await pilot.pause(0.3)
        table = app.query_one(FleetTable)
        assert [str(table.get_cell(str(s), "armed")) for s in (1, 2, 3)] == ["no"] * 3
        assert sum("land -> ACCEPTED" in x for x in log_lines(app)) == 3
        assert any(" v4 " in x and "lost" in x for x in log_lines(app)), log_lines(app)

        # the simulated world moves its static target on the operator's word (over zenoh)
        await type_command(pilot, "target 1,2,7")
        await wait_for(pilot, lambda: app.last_view.map.target is not None and
                       max(abs(a - b) for a, b in zip(app.last_view.map.target, (1, 2, 7),
                                                      strict=True)) < 1e-6, 10, "target moved")

        await type_command(pilot, "quit")
        # vehicle 4 was last heard armed in the air: quitting asks; leave it (it is dead)
        await wait_for(pilot, lambda: type(app.screen).__name__ == "QuitScreen", 10)
        await pilot.press("v")
        await wait_for(pilot, lambda: gcs.status.closed, 60, "closed")
    assert gcs.proc.returncode == 0
    assert not any(_alive(p) for p in children), "a process was left behind"
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["captured"] is True and report["mode"] == "sitl"
    assert (tmp_path / "trajectories.csv").exists()
    assert list((tmp_path / "tlogs").glob("*.tlog"))
