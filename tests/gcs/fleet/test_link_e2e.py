"""Link handling against real vehicle processes: loss and return, udpout, ports in use."""

from __future__ import annotations

import asyncio
import os
import signal
import socket

import pytest

from gcs.fleet import EndpointError, Fleet, LinkBack, LinkLost
from protocol.mavlink import mavlink
from protocol.px4 import FlightMode

SPEED = 4.0
FIRST = 20
pytestmark = pytest.mark.timeout(60)


async def next_event(events, kind: type, timeout: float):
    """The next event of ``kind`` (others are skipped), within ``timeout`` wall seconds."""
    async with asyncio.timeout(timeout):
        async for event in events:
            if isinstance(event, kind):
                return event
    raise AssertionError(f"fleet closed before a {kind.__name__}")


async def test_stopped_vehicle_is_lost_within_the_timeout_and_back_after(processes):
    stopped_proc = processes.vehicle(FIRST, SPEED, (0, 0), None, "--no-world")
    processes.vehicle(FIRST + 1, SPEED, (3, 0), None, "--no-world")
    async with Fleet(count=2, first_instance=FIRST, speed_factor=SPEED) as fleet:
        await fleet.wait_connected(15.0)
        lost_v, other = fleet[21], fleet[22]
        other.set_position_target(other.state.position)  # keep a stream going meanwhile
        events = fleet.events()
        loop = asyncio.get_running_loop()
        os.kill(stopped_proc.pid, signal.SIGSTOP)
        try:
            t_stop = loop.time()
            lost = await next_event(events, LinkLost, timeout=3.5 / SPEED + 2.0)
            after = (loop.time() - t_stop) * SPEED  # simulation seconds
            assert lost.sysid == 21
            # Its last heartbeat came at most 1 s before the stop: lost 2..3 s after it.
            assert 2.0 - 0.2 <= after <= 3.5, f"reported lost {after:.2f} s (sim) after stop"
            assert 3.0 <= lost.silent_s < 3.3
            s = lost_v.state
            assert s.link_lost and not s.connected and s.heartbeat_age_s >= 3.0
            # The other vehicle is still served: telemetry, commands, parameters, setpoints.
            so = await other.wait_vehicle_time(1.5)
            assert so.connected and so.heartbeat_age_s < 1.5
            assert (await other.get_param("MPC_XY_P")).value == pytest.approx(0.95)
            await other.start_offboard()
            await other.wait_mode(FlightMode.OFFBOARD, 5.0)
        finally:
            os.kill(stopped_proc.pid, signal.SIGCONT)
        back = await next_event(events, LinkBack, timeout=5.0)
        assert back.sysid == 21 and back.outage_s > 0.0
        s = await lost_v.wait_vehicle_time(1.0)
        assert s.connected and not s.link_lost
        assert not any(isinstance(e, LinkLost) and e.sysid == 22 for e in _drain(events))


def _drain(events) -> list:
    out = []
    while (e := events.get_nowait()) is not None:
        out.append(e)
    return out


async def test_udpout_reaches_a_vehicle_at_its_own_port(processes):
    # Instance 20 listens on 14580+20; the fleet sends first from an ephemeral port.
    processes.vehicle(FIRST, SPEED, (2, 1), None, "--no-world")
    async with Fleet({21: "udpout://127.0.0.1:14600"}, speed_factor=SPEED) as fleet:
        await fleet.wait_connected(15.0)
        s = fleet[21].state
        assert s.position == pytest.approx((2.0, 1.0, 0.0), abs=0.05)
        assert (await fleet[21].get_param("MAV_SYS_ID")).value == 21


async def test_port_in_use_is_named():
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", 14569))
    try:
        fleet = Fleet(count=2, first_instance=28)
        with pytest.raises(EndpointError, match="14569"):
            await fleet.start()
        await fleet.close()
        # The first endpoint was closed again: its port is free.
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.bind(("127.0.0.1", 14568))
        probe.close()
    finally:
        blocker.close()


async def test_frames_from_other_systems_and_garbage_are_dropped(processes):
    processes.vehicle(FIRST, SPEED, (1, 1), None, "--no-world")
    async with Fleet(count=1, first_instance=FIRST, speed_factor=SPEED) as fleet:
        await fleet.wait_connected(15.0)
        v = fleet[21]
        # Another system (sysid 7) on the same port, as on 14550 with >10 instances.
        rogue_mav = mavlink.MAVLink(None, srcSystem=7, srcComponent=1)
        rogue = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            frames = [
                mavlink.MAVLink_heartbeat_message(2, 12, 129, FlightMode.OFFBOARD.value, 4, 3).pack(
                    rogue_mav
                ),
                mavlink.MAVLink_local_position_ned_message(1, 100.0, 0, -50.0, 0, 0, 0).pack(
                    rogue_mav
                ),
                b"\xfd\x09truncated",
                b"hello, not MAVLink at all",
            ]
            for f in frames:
                rogue.sendto(f, ("127.0.0.1", 14560))
            await v.wait_for(
                lambda s: (
                    v.link_stats.get("foreign", 0) >= 2
                    and v.link_stats.get("bad_frame", 0) >= 1
                    and v.link_stats.get("truncated", 0) >= 1
                ),
                10.0,
                "past the rogue frames",
            )
        finally:
            rogue.close()
        s = await v.wait_vehicle_time(0.5)
        assert not s.armed and s.mode == FlightMode.HOLD
        assert s.position == pytest.approx((1.0, 1.0, 0.0), abs=0.05)
        # Replies still go to the vehicle, not to the rogue's address.
        assert (await v.get_param("MAV_SYS_ID")).value == 21
