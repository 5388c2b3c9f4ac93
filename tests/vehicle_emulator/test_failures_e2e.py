"""Failure injection against a real vehicle process, watched by the GCS's own Fleet:
a motor that stops crashes the vehicle, a MAVLink signal loss is a lost link and its end
a link back. The failures go in as MAV_CMD_INJECT_FAILURE, as MAVSDK's failure plugin
sends them."""

from __future__ import annotations

import asyncio

import pytest

from gcs.fleet import (
    ArmedChanged,
    CommandError,
    Fleet,
    LinkBack,
    LinkLost,
    MavResult,
    StatusText,
)
from protocol.mavlink import mavlink

M = mavlink
SPEED = 4.0
INSTANCE = 31
SYSID = INSTANCE + 1
pytestmark = pytest.mark.timeout(90)


async def next_event(events, kind: type, timeout: float, cond=lambda e: True):
    async with asyncio.timeout(timeout):
        async for event in events:
            if isinstance(event, kind) and cond(event):
                return event
    raise AssertionError(f"fleet closed before a {kind.__name__}")


async def inject(v, unit: int, kind: int, instance: int = 0, check: bool = True) -> MavResult:
    return await v.command_long(M.MAV_CMD_INJECT_FAILURE, unit, kind, instance, 0, 0, 0, 0,
                                check=check)  # fmt: skip


async def test_failure_injection_needs_sys_failure_en(processes):
    processes.vehicle(INSTANCE, SPEED, (0, 0), None)
    async with Fleet(count=1, first_instance=INSTANCE, speed_factor=SPEED) as fleet:
        await fleet.wait_connected(15.0)
        v = fleet[SYSID]
        events = fleet.events()
        with pytest.raises(CommandError) as err:
            await inject(v, M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF, 1)
        assert err.value.result == MavResult.DENIED
        said = await next_event(events, StatusText, 5.0)
        assert said.text == "Failure injection disabled"


async def test_motor_off_crashes_and_the_gcs_sees_it(processes):
    processes.vehicle(INSTANCE, SPEED, (0, 0), {"SYS_FAILURE_EN": 1})
    async with Fleet(count=1, first_instance=INSTANCE, speed_factor=SPEED) as fleet:
        await fleet.wait_connected(15.0)
        v = fleet[SYSID]
        await v.arm()
        await v.takeoff(6.0)
        s = await v.wait_for(lambda s: s.position is not None and s.position[2] > 5.8, 30.0,
                             "at 6 m")  # fmt: skip
        events = fleet.events()
        await inject(v, M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF, 1)
        disarmed = await next_event(events, ArmedChanged, 20.0, lambda e: not e.armed)
        assert disarmed.sysid == SYSID
        s = await v.wait_for(lambda s: s.position[2] < 0.05 and not s.in_air, 10.0, "down")
        texts = [t.text for t in s.status_texts]
        assert "Failure injected: motor 1 off" in texts
        assert any(t.startswith("Crash: ground impact") for t in texts), texts
        assert not s.armed and s.position[2] == pytest.approx(0.0, abs=0.05)


async def test_mavlink_signal_off_is_link_lost_and_ok_brings_it_back(processes):
    processes.vehicle(INSTANCE, SPEED, (0, 0), {"SYS_FAILURE_EN": 1})
    async with Fleet(count=1, first_instance=INSTANCE, speed_factor=SPEED) as fleet:
        await fleet.wait_connected(15.0)
        v = fleet[SYSID]
        events = fleet.events()
        t0 = (await v.wait_vehicle_time(0.1)).vehicle_time_s
        await inject(v, M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL, M.FAILURE_TYPE_OFF)
        loop = asyncio.get_running_loop()
        t_off = loop.time()
        lost = await next_event(events, LinkLost, 3.5 / SPEED + 2.0)
        after = (loop.time() - t_off) * SPEED  # simulation seconds
        assert lost.sysid == SYSID
        assert after <= 3.5, f"link lost reported {after:.2f} s (sim) after the failure"
        assert 3.0 <= lost.silent_s < 3.5
        await asyncio.sleep(0)  # the vehicle stays silent meanwhile:
        assert v.state.link_lost
        # The one frame the vehicle still hears: the injection that ends the failure.
        await inject(v, M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL, M.FAILURE_TYPE_OK)
        back = await next_event(events, LinkBack, 5.0)
        assert back.sysid == SYSID  # outage_s counts from the LinkLost report
        s = await v.wait_for(lambda s: s.heartbeat_age_s < 0.5, 5.0, "a fresh heartbeat")
        assert s.connected and not s.link_lost
        # Silent for the whole outage: the first news after it is at least 3 s later.
        assert s.vehicle_time_s > t0 + 3.0
