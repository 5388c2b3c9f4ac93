"""`uav-hunt console --attach` against a real `uav-hunt run fig5` (SITL: router, world and
four emulated PX4 over MAVLink/UDP and zenoh on 127.0.0.1): the watcher shows the phases
and the vehicles the run flies, and the ground station gone once the run has ended. Run it
under the machine-wide lock (flock /tmp/sitl.lock)."""

from __future__ import annotations

import asyncio
import json
import subprocess

import pytest

from mission.console.attach import AttachApp
from protocol.zenoh_session import ZenohOptions, free_tcp_port
from tests.mission.console.conftest import SIZE, log_lines, wait_for

pytestmark = pytest.mark.timeout(300)


async def test_attach_shows_the_phase_and_vehicles_of_a_running_run(tmp_path, processes):
    port = free_tcp_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    out = tmp_path / "run"
    run = processes.start("-m", "mission", "run", "fig5", "--zenoh-listen", endpoint,
                          "--out", str(out), "--no-plots", "--json",
                          stdout=subprocess.PIPE)
    app = AttachApp("fig5", ZenohOptions(connect=(endpoint,)))
    phases: list[str] = []
    rows: set[tuple[int, ...]] = set()

    def look() -> None:
        v = app.last_view
        if v is not None:
            if not phases or phases[-1] != v.hunt.phase:
                phases.append(v.hunt.phase)
            rows.add(tuple(r.sysid for r in v.rows))

    # the run says where its router listens once it is up: then the watcher connects
    loop = asyncio.get_running_loop()
    end = loop.time() + 60
    while f"zenoh router {endpoint}" not in processes.log(run):
        assert run.poll() is None and loop.time() < end, processes.log(run)
        await asyncio.sleep(0.05)
    assert f"--attach --arena fig5 --zenoh-connect {endpoint}" in processes.log(run)

    async with app.run_test(size=SIZE) as pilot:
        def seen(pred) -> bool:
            look()
            return pred()

        await wait_for(pilot, lambda: seen(lambda: "hunt" in phases), 120, "hunting")
        assert app.state is not None and app.state.line.startswith("attached to fig5")
        await wait_for(pilot, lambda: seen(lambda: app.last_view.hunt.phase == "landed"
                                           or app.state.line == "ground station gone"),
                       150, "landed")
        await wait_for(pilot, lambda: seen(lambda: app.state.line == "ground station gone"),
                       60, "ground station gone")
        lines = log_lines(app)
        last = app.last_view
    stdout, _ = run.communicate(timeout=60)
    assert run.returncode == 0, processes.log(run)
    report = json.loads(stdout)
    assert report["captured"] is True
    assert rows == {tuple(v["sysid"] for v in report["vehicles"])} == {(1, 2, 3, 4)}
    # the phases in order, captured among them (it lasts one control tick in a run)
    order = ["takeoff", "approach", "hunt", "captured", "landing", "landed"]
    assert [p for p in order if p in phases] == [p for p in phases if p in order]
    assert phases[-1] == "landed", phases
    assert any("phase hunt -> captured" in x for x in lines), lines
    assert last.hunt.captured_in_s == pytest.approx(report["capture_time_s"], abs=0.5)
    assert all(r.link == "ok" for r in last.rows)
    assert not any(r.armed for r in last.rows)
    assert report["mode"] == "sitl"
