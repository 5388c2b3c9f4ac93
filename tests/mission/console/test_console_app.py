"""Pilot tests of the console against in-process vehicles (fast and deterministic)."""

from __future__ import annotations

import json
from pathlib import Path

from mission.backends.contract import BackendEvent
from mission.console.session import ConsoleSession
from mission.console.widgets import FleetTable, HuntPanel
from mission.run import RunOptions
from mission.scenario import find_scenario, load_scenario
from tests.mission.console.conftest import SIZE, inprocess_app, log_lines, type_command, wait_for


def _cell(app, sysid: int, column: str) -> str:
    table = app.query_one(FleetTable)
    return str(table.get_cell(str(sysid), column))


async def test_start_flies_fig5_to_captured_then_land_all_disarms(tmp_path):
    app = inprocess_app(tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, app.ready.is_set, 10, "the backend")
        await pilot.pause(0.3)
        # nothing flies until the operator says so
        assert app.session.phase == "idle"
        assert [_cell(app, s, "armed") for s in (1, 2, 3, 4)] == ["no"] * 4
        await type_command(pilot, "start", keys=True)
        await wait_for(pilot, lambda: app.session.phase == "captured" and not app.session.busy
                       and app.last_view.hunt.phase == "captured", 60, "captured, shown")
        panel = str(app.query_one(HuntPanel).content)
        assert "captured" in panel.split("\n")[0]
        view = app.last_view
        assert view.hunt.within == 4 and view.hunt.captured_in_s is not None
        assert 3.0 < view.hunt.captured_in_s < 6.0  # the headless run: 3.94 s
        assert 20.0 < view.hunt.path_m < 40.0  # paper 36.07 m, lower bound 24.05 m
        assert view.hunt.min_separation_m > 0.5
        assert [_cell(app, s, "mode") for s in (1, 2, 3, 4)] == ["Hold"] * 4
        assert all(float(_cell(app, s, "vertex")) < 0.3 for s in (1, 2, 3, 4))
        lines = log_lines(app)
        assert any("phase approach -> hunt" in line for line in lines)
        # the log is in the order things happened (vehicle events before a later phase)
        stamps = [float(line.split()[0]) for line in lines if line[:8].strip()
                  .replace(".", "", 1).isdigit()]
        assert len(stamps) > 20 and stamps == sorted(stamps)
        assert any(line.strip().endswith("vehicle 3: hold -> ACCEPTED") for line in lines)

        await type_command(pilot, "land all")
        await wait_for(pilot, lambda: app.session.phase == "landed"
                       and app.last_view.hunt.phase == "landed", 60, "landed, shown")
        await pilot.pause(0.2)  # the table too
        assert [_cell(app, s, "armed") for s in (1, 2, 3, 4)] == ["no"] * 4
        assert [_cell(app, s, "landed") for s in (1, 2, 3, 4)] == ["on_ground"] * 4
        assert sum("land -> ACCEPTED" in line for line in log_lines(app)) == 4

        await type_command(pilot, "quit")  # nothing in the air: no question
        await wait_for(pilot, lambda: app.session.closed, 30, "closed")
    report = json.loads((tmp_path / "run" / "report.json").read_text())
    assert report["captured"] is True and report["scenario"] == "fig5"
    assert (tmp_path / "run" / "trajectories.csv").exists()
    assert app.report["total_path_length_m"] == report["total_path_length_m"]


async def test_refused_command_logs_mav_result_and_statustext(tmp_path):
    # idle time at wall speed: the armed vehicle disarms itself after 10 s (COM_DISARM_PRFLT)
    app = inprocess_app(tmp_path, idle_speed=1.0)
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, app.ready.is_set, 10, "the backend")
        await type_command(pilot, "takeoff 3 2")  # vehicle 2 is disarmed
        await wait_for(pilot, lambda: any("takeoff ->" in x for x in log_lines(app)), 10)
        line = next(x for x in log_lines(app) if "takeoff ->" in x)
        assert line.strip().endswith(
            "vehicle 2: takeoff -> TEMPORARILY_REJECTED (Takeoff denied: disarmed)"
        )
        # the selected row (the cursor starts on vehicle 1) is the default target
        await type_command(pilot, "arm")
        await wait_for(pilot, lambda: any("arm ->" in x for x in log_lines(app)), 10)
        assert any(x.strip().endswith("vehicle 1: arm -> ACCEPTED") for x in log_lines(app))
        await wait_for(pilot, lambda: _cell(app, 1, "armed") == "yes", 10, "armed in the table")
        assert _cell(app, 2, "armed") == "no"


async def test_typo_gives_one_line_message_not_a_traceback(tmp_path):
    app = inprocess_app(tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, app.ready.is_set, 10, "the backend")
        await type_command(pilot, "lnad all", keys=True)
        await wait_for(pilot, lambda: app.messages, 10, "a message")
        assert app.messages == ["unknown command 'lnad'; did you mean land? (`help` lists them)"]
        await type_command(pilot, "takeoff high")
        await wait_for(pilot, lambda: len(app.messages) == 2, 10)
        assert app.messages[1].startswith("takeoff: expected an altitude in metres first")
        message = str(app.query_one("#message").content)
        assert message == app.messages[1] and "\n" not in message
        assert app.session.phase == "idle" and app.is_running


async def test_target_param_detail_and_kill_confirmation(tmp_path):
    app = inprocess_app(tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, app.ready.is_set, 10, "the backend")
        await type_command(pilot, "target 1,2,7")
        await wait_for(pilot, lambda: app.last_view.map.target is not None
                       and list(app.last_view.map.target) == [1.0, 2.0, 7.0], 10, "moved")
        await type_command(pilot, "param MIS_TAKEOFF_ALT 3.5 2")
        await wait_for(pilot, lambda: any("read back" in x for x in log_lines(app)), 10)
        assert any(x.endswith("vehicle 2: MIS_TAKEOFF_ALT set 3.5, read back 3.5")
                   for x in log_lines(app))
        await type_command(pilot, "param NO_SUCH_PARAM 2 2")
        await wait_for(pilot, lambda: any("NO_SUCH_PARAM" in x for x in log_lines(app)), 10)

        await type_command(pilot, "kill 3")
        await wait_for(pilot, lambda: type(app.screen).__name__ == "ConfirmScreen", 10)
        await pilot.press("n")
        await wait_for(pilot, lambda: any("kill: cancelled" in x for x in log_lines(app)), 10)

        await type_command(pilot, "detail 2")
        await wait_for(pilot, lambda: type(app.screen).__name__ == "DetailScreen", 10)
        screen = app.screen
        await pilot.pause(0.2)
        assert "vehicle 2" in str(screen.query_one("#telemetry").content)
        line = screen.query_one("#param-line")
        line.focus()
        line.value = "MIS_TAKEOFF_ALT"
        await pilot.press("enter")
        await wait_for(pilot, lambda: len(screen.query_one("#param-log").lines) > 0, 10)
        assert screen.query_one("#param-log").lines[-1].text == "MIS_TAKEOFF_ALT = 3.5"
        await pilot.press("escape")
        await wait_for(pilot, lambda: type(app.screen).__name__ != "DetailScreen", 10)


async def test_quit_with_vehicles_in_the_air_asks_and_lands(tmp_path):
    app = inprocess_app(tmp_path, idle_speed=2.0)  # takeoff before the preflight auto-disarm
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, app.ready.is_set, 10, "the backend")
        await type_command(pilot, "arm all")
        await type_command(pilot, "takeoff 2 all")
        await wait_for(pilot, lambda: all(r.in_air for r in app.last_view.rows), 30, "airborne")
        await type_command(pilot, "quit")
        await wait_for(pilot, lambda: type(app.screen).__name__ == "QuitScreen", 10)
        await pilot.press("c")  # cancel: still running
        await wait_for(pilot, lambda: any("quit: cancelled" in x for x in log_lines(app)), 10)
        await type_command(pilot, "quit")
        await wait_for(pilot, lambda: type(app.screen).__name__ == "QuitScreen", 10)
        await pilot.press("l")
        await wait_for(pilot, lambda: app.session.closed, 60, "closed")
    status = app.session.backend.inner.vehicle_status()
    assert not any(s.armed for s in status.values())
    assert not (tmp_path / "run" / "report.json").exists()  # no hunt flown: no report


async def test_hunt_from_the_air_with_another_strategy(tmp_path):
    app = inprocess_app(tmp_path, idle_speed=2.0)  # takeoff before the preflight auto-disarm
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, app.ready.is_set, 10, "the backend")
        await type_command(pilot, "hunt")  # on the ground: refused, one line
        await wait_for(pilot, lambda: any(x.startswith("hunt: vehicles") for x in log_lines(app)))
        await type_command(pilot, "strategy sliding_mode")
        await type_command(pilot, "arm all")
        await type_command(pilot, "takeoff 3 all")
        await wait_for(pilot, lambda: all(r.in_air and r.mode == "Hold"
                                          for r in app.last_view.rows), 30, "holding in the air")
        await type_command(pilot, "hunt")
        await wait_for(pilot, lambda: app.session.phase == "captured" and not app.session.busy
                       and app.last_view.hunt.phase == "captured", 60, "captured, shown")
        assert app.last_view.hunt.strategy == "sliding_mode"
        assert app.last_view.hunt.within == 4


async def test_command_palette_offers_the_commands_and_prefills_the_command_line(tmp_path):
    app = inprocess_app(tmp_path, idle_speed=2.0)
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, app.ready.is_set, 10, "the backend")
        await pilot.press("ctrl+p")
        await wait_for(pilot, lambda: type(app.screen).__name__ == "CommandPalette", 10)
        await pilot.press(*"arm all")
        await pilot.pause(0.5)  # the palette searches in a worker
        await pilot.press("enter")
        # `arm` takes arguments: the command line opens with the command typed
        await wait_for(pilot, lambda: app.command_input.has_focus, 10, "the command line")
        assert app.command_input.value == "arm "
        await pilot.press(*"all", "enter")
        try:
            await wait_for(pilot, lambda: sum("arm -> ACCEPTED" in x for x in log_lines(app))
                           == 4, 10, "four vehicles armed")
        except AssertionError:
            raise AssertionError(log_lines(app)) from None
        assert [_cell(app, s, "armed") for s in (1, 2, 3, 4)] == ["yes"] * 4
        await type_command(pilot, "disarm all")
        await wait_for(pilot, lambda: all(_cell(app, s, "armed") == "no" for s in (1, 2, 3, 4)),
                       10, "disarmed")
        await type_command(pilot, "quit")
        await wait_for(pilot, lambda: app.session.closed, 30, "closed")


class _EventsOnly:
    """A stand-in backend (a fake: only the one call this test needs) holding one event."""

    def __init__(self) -> None:
        self.events = [BackendEvent(3.64, 4, "statustext", "[INFO] Mode: Offboard")]

    def take_events(self) -> list[BackendEvent]:
        out, self.events = self.events, []
        return out


def test_a_session_line_comes_after_the_vehicle_events_received_before_it():
    # the events are otherwise passed on every publishing period: a phase change said in
    # between showed above a STATUSTEXT sent 3 s before it (a snapshot caught it)
    said: list[str] = []
    scenario = load_scenario(find_scenario("fig5"))
    session = ConsoleSession(scenario, RunOptions(out_dir=Path("unused")),
                             lambda text, style: said.append(text))
    session.backend = _EventsOnly()  # type: ignore[assignment]
    session.say("   6.52  phase approach -> hunt")
    session.pass_events()  # nothing left: no line twice
    assert said == ["   3.64  v4  [INFO] Mode: Offboard", "   6.52  phase approach -> hunt"]
