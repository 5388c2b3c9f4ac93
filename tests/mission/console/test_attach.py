"""`uav-hunt console --attach`: the read-only App fed by a real StatePublisher over a zenoh
router on 127.0.0.1 (no vehicles): it waits for a ground station, shows its phase and vehicle
rows, two watchers at once, refuses commands, and says when the ground station has gone."""

from __future__ import annotations

import pytest

from gcs.publication import StatePublisher
from mission.cli import main
from mission.console.attach import AttachApp, WatchDetailScreen, discover_arenas
from mission.console.mirror import payloads_from_view, view_from_payloads
from mission.console.widgets import FleetTable
from protocol.gcs_state import FleetStatus, GcsPlan, GcsStatus, VehicleStatus
from protocol.payloads import Obstacle
from protocol.zenoh_session import ZenohOptions, close_quietly, open_session
from tests.mission.console.conftest import SIZE, log_lines, type_command, wait_for

ARENA = "attachtest"


def _status(phase: str, t: float = 5.0) -> GcsStatus:
    return GcsStatus(t, phase, "pso", "position", scenario="fig5", arena=ARENA, elapsed_s=2.0,
                     within=2, hunters=3, capture_radius=0.3, path_m=4.5,
                     target=(4.0, 0.0, 8.0))


FLEET = FleetStatus(5.0, tuple(
    VehicleStatus(s, True, 0.3, "Offboard", True, "in_air", position=(s, 0.0, 5.0),
                  vertex=(s, 1.0, 8.0), vertex_distance=3.2, speed=0.5, in_air=True)
    for s in (1, 2, 3)))
PLAN = GcsPlan(5.0, (-10, -10, 0), (10, 10, 12),
               obstacles=(Obstacle.cylinder("p", 2.0, 2.0, 0.5, 10.0),),
               vertices={s: (s, 1.0, 8.0) for s in (1, 2, 3)},
               paths={1: ((1.0, 0.0, 5.0), (1.0, 0.5, 6.5), (1.0, 1.0, 8.0))})


@pytest.fixture
def gcs_session(zenoh_router):
    s = open_session(connect=[zenoh_router])
    yield s
    close_quietly(s)


def _app(endpoint: str) -> AttachApp:
    return AttachApp(ARENA, ZenohOptions(connect=(endpoint,)))


def _cells(app: AttachApp, sysid: int) -> list[str]:
    table = app.query_one(FleetTable)
    return [str(c) for c in table.get_row(str(sysid))]


async def test_waits_shows_phase_and_rows_then_gone(zenoh_router, gcs_session):
    app = _app(zenoh_router)
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, lambda: app.state is not None, 10, "first look")
        assert app.state.line == f"waiting for a ground station on {ARENA}"
        assert app.last_view is None

        pub = StatePublisher(gcs_session, ARENA, "g1")
        try:
            pub.publish(_status("hunt"), FLEET, PLAN, events=[(4.0, "   4.00  phase approach "
                                                              "-> hunt", "phase")])
            await wait_for(pilot, lambda: app.last_view is not None, 10, "a view")
            assert app.state.line.startswith(f"attached to {ARENA}")
            view = app.last_view
            assert view.hunt.phase == "hunt" and view.hunt.strategy == "pso"
            assert [r.sysid for r in view.rows] == [1, 2, 3]
            assert {r.mode for r in view.rows} == {"Offboard"}
            assert set(view.map.vertices) == {1, 2, 3} and set(view.map.paths) == {1}
            assert [o.id for o in view.map.obstacles] == ["p"]
            await pilot.pause(0.3)
            cells = _cells(app, 2)
            assert cells[0] == "2" and cells[1] == "ok" and cells[3] == "Offboard"
            assert "phase          hunt" in app.hunt_panel._shown.plain
            await wait_for(pilot, lambda: any("approach -> hunt" in x for x in log_lines(app)),
                           5, "the event line")

            # a phase change reaches the watcher
            pub.publish(_status("captured", 6.0), FLEET, PLAN)
            await wait_for(pilot, lambda: app.last_view.hunt.phase == "captured", 5, "captured")

            # read-only: commands other than quit/detail are refused in one line
            await type_command(pilot, "land all")
            assert app.messages[-1] == f"read-only: attached to {ARENA}"
            await type_command(pilot, "detail 2")
            await wait_for(pilot, lambda: isinstance(app.screen, WatchDetailScreen), 5, "detail")
            await pilot.press("escape")
            await wait_for(pilot, lambda: not isinstance(app.screen, WatchDetailScreen), 5,
                           "back")
        finally:
            pub.close()
        await wait_for(pilot, lambda: app.state.line == "ground station gone", 10, "gone")
        assert "ground station gone" in str(app.message_line.render())
        await type_command(pilot, "quit")
    assert app.return_code == 0


async def test_two_watchers_at_once_and_a_late_joiner(zenoh_router, gcs_session):
    pub = StatePublisher(gcs_session, ARENA, "g2")
    try:
        pub.publish(_status("approach"), FLEET, PLAN)
        first, second = _app(zenoh_router), _app(zenoh_router)
        async with first.run_test(size=SIZE) as p1, second.run_test(size=SIZE) as p2:
            # both joined after the publication: the queryable answers them at once
            await wait_for(p1, lambda: first.last_view is not None, 10, "first watcher")
            await wait_for(p2, lambda: second.last_view is not None, 10, "second watcher")
            for app in (first, second):
                assert app.last_view.hunt.phase == "approach"
                assert [r.sysid for r in app.last_view.rows] == [1, 2, 3]
            assert discover_arenas(gcs_session) == [ARENA]
            pub.publish(_status("hunt", 7.0), FLEET, PLAN)
            await wait_for(p1, lambda: first.last_view.hunt.phase == "hunt", 5, "first: hunt")
            await wait_for(p2, lambda: second.last_view.hunt.phase == "hunt", 5, "second: hunt")
    finally:
        pub.close()


def test_view_round_trip_keeps_what_the_console_shows():
    view = view_from_payloads(_status("hunt"), FLEET, PLAN)
    status, fleet, plan = payloads_from_view(view, scenario="fig5", arena=ARENA)
    again = view_from_payloads(status, fleet, plan)
    assert again.hunt == view.hunt
    assert [(r.sysid, r.mode, r.link, r.speed, r.vertex_distance) for r in again.rows] == [
        (r.sysid, r.mode, r.link, r.speed, r.vertex_distance) for r in view.rows]
    assert plan == PLAN


def test_cli_attach_needs_no_scenario_and_refuses_flying_options(capsys):
    assert main(["console", "--attach", "--inprocess"]) == 2
    assert "--inprocess not with it" in capsys.readouterr().err
    assert main(["console"]) == 2
    assert "give a SCENARIO" in capsys.readouterr().err
    assert main(["console", "fig5", "--arena", "x"]) == 2
    assert "go with --attach" in capsys.readouterr().err


def test_cli_attach_without_a_ground_station_says_so(zenoh_router, capsys):
    assert main(["console", "--attach", "--zenoh-connect", zenoh_router]) == 2
    assert "no ground station on this zenoh network: give --arena" in capsys.readouterr().err
