"""The Fleet flies several real vehicle processes spawned at different homes, over real UDP.

World ENU positions must match where each vehicle was spawned, and world
targets must put the vehicles exactly where asked: that proves the local
NED <-> world ENU conversion at the MAVLink boundary.
"""

from __future__ import annotations

import asyncio
import math

import pytest

from gcs.fleet import (
    ArmedChanged,
    CommandError,
    Fleet,
    LandedState,
    MavResult,
    ModeChanged,
    NotReady,
    q_ned_from_euler,
)
from protocol.mavlink import mavlink
from protocol.px4 import FlightMode

SPEED = 4.0
FIRST = 20  # instances 20.. (ports 14560..), clear of the vehicle tests' 0..9
HOMES = [(0.0, 0.0), (6.0, -4.0), (-3.5, 8.25)]  # world ENU (east, north) of instances 20, 21, 22
HOVER_THRUST = 1.0 * 9.80665 / (4 * 5.0)  # m g / (4 T_MAX) of the default airframe
pytestmark = pytest.mark.timeout(90)


def start_vehicles(processes, homes=HOMES) -> None:
    for i, home in enumerate(homes):
        processes.vehicle(FIRST + i, SPEED, home, None, "--no-world")


async def take_off(fleet: Fleet, altitude: float) -> None:
    vehicles = list(fleet)
    await asyncio.gather(*(v.arm() for v in vehicles))
    await asyncio.gather(*(v.takeoff(altitude) for v in vehicles))
    await asyncio.gather(
        *(
            v.wait_position((home[0], home[1], altitude), radius=0.3, timeout=20.0)
            for v, home in zip(vehicles, HOMES, strict=True)
        )
    )


def drain(events) -> list:
    out = []
    while (e := events.get_nowait()) is not None:
        out.append(e)
    return out


async def test_vehicles_appear_at_their_homes_and_take_off_to_altitude(processes):
    start_vehicles(processes)
    async with Fleet(count=3, first_instance=FIRST, speed_factor=SPEED) as fleet:
        events = fleet.events()
        await fleet.wait_connected(15.0)
        assert sorted(fleet.vehicles) == [21, 22, 23]
        for v, (east, north) in zip(fleet, HOMES, strict=True):
            s = v.state
            assert s.connected and not s.link_lost
            assert s.mode == FlightMode.HOLD and s.custom_mode == FlightMode.HOLD.value
            assert not s.armed and s.landed_state == LandedState.ON_GROUND and not s.in_air
            assert s.local_frame is not None
            if s.local_frame.source != "GPS_GLOBAL_ORIGIN":  # HOME_POSITION may come first
                s = await v.wait_for(
                    lambda s: s.local_frame.source == "GPS_GLOBAL_ORIGIN", 5.0, "on GPS origin"
                )
            assert s.position == pytest.approx((east, north, 0.0), abs=0.05)
            assert s.home == pytest.approx((east, north, 0.0), abs=0.05)
            assert s.position_ned == pytest.approx((0.0, 0.0, 0.0), abs=1e-3)
            assert s.velocity == pytest.approx((0.0, 0.0, 0.0), abs=1e-3)
            assert s.battery is not None and s.battery.remaining == pytest.approx(1.0, abs=0.05)
            assert s.attitude is not None and s.attitude.yaw_enu == pytest.approx(math.pi / 2)
        # The formation is right: pairwise distances equal the spawn geometry.
        p = [v.state.position for v in fleet]
        assert math.dist(p[1], p[2]) == pytest.approx(math.dist(HOMES[1], HOMES[2]), abs=0.05)

        await take_off(fleet, 3.0)
        for v in fleet:
            # The mode comes with the 1 Hz heartbeat: Takeoff ends in Hold.
            await v.wait_mode(FlightMode.HOLD, 3.0)
            s = await v.wait_vehicle_time(1.0)
            assert s.position[2] == pytest.approx(3.0, abs=0.3)
            assert s.armed and s.in_air
            assert any("Takeoff" in t.text for t in s.status_texts)
        seen = drain(events)
        for sysid in fleet.vehicles:
            assert ArmedChanged(sysid, True) in seen
            assert any(
                isinstance(e, ModeChanged) and e.sysid == sysid and e.new == FlightMode.TAKEOFF
                for e in seen
            ), seen


async def test_commands_offboard_formation_and_attitude_hold(processes):
    start_vehicles(processes)
    async with Fleet(count=3, first_instance=FIRST, speed_factor=SPEED) as fleet:
        await fleet.wait_connected(15.0)
        vehicles = list(fleet)
        with pytest.raises(NotReady):
            await vehicles[0].start_offboard()  # no setpoint stream yet
        await take_off(fleet, 3.0)

        # Disarming in the air is refused unless forced.
        with pytest.raises(CommandError) as refused:
            await vehicles[0].disarm()
        err = refused.value
        assert err.sysid == 21 and err.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM
        assert err.result == MavResult.TEMPORARILY_REJECTED
        assert "vehicle 21" in str(err) and "TEMPORARILY_REJECTED" in str(err)
        assert (await vehicles[0].wait_vehicle_time(0.5)).armed

        # Offboard: stream the current position first, then switch.
        for v in vehicles:
            v.set_position_target(v.state.position, yaw_enu=math.pi / 2)
        await asyncio.gather(*(v.start_offboard() for v in vehicles))
        await asyncio.gather(*(v.wait_mode(FlightMode.OFFBOARD, 5.0) for v in vehicles))

        # A triangle in the world frame, 2.5 m around (1, 2) at 4 m: each vehicle flies
        # from its own home to its vertex, commanded in world ENU only.
        centre, radius = (1.0, 2.0, 4.0), 2.5
        targets = [
            (
                centre[0] + radius * math.cos(math.radians(a)),
                centre[1] + radius * math.sin(math.radians(a)),
                centre[2],
            )
            for a in (210.0, 330.0, 90.0)
        ]
        for v, t in zip(vehicles, targets, strict=True):
            v.set_position_target(t, yaw_enu=0.0)  # all face east
        states = await asyncio.gather(
            *(
                v.wait_position(t, radius=0.2, timeout=30.0)
                for v, t in zip(vehicles, targets, strict=True)
            )
        )
        for s, t, (east, north) in zip(states, targets, HOMES, strict=True):
            # Independent check in the vehicle's own frame: NED relative to its home.
            assert s.position_ned == pytest.approx((t[1] - north, t[0] - east, -t[2]), abs=0.25)
        side = radius * math.sqrt(3.0)
        for a, b in ((0, 1), (1, 2), (2, 0)):
            assert math.dist(states[a].position, states[b].position) == pytest.approx(side, abs=0.4)
        s = await vehicles[0].wait_for(
            lambda s: abs(s.attitude.yaw_enu) < 0.05, 10.0, "facing east"
        )
        assert s.attitude.yaw == pytest.approx(math.pi / 2, abs=0.05)  # NED: east is +90 deg

        # Attitude + thrust for vehicle 21: level, same heading, hover thrust with a tiny
        # altitude P-D loop driven by its telemetry; the altitude must hold.
        v = vehicles[0]
        s = v.state
        q = q_ned_from_euler(0.0, 0.0, s.attitude.yaw)
        z_ref, t_end = s.position[2], s.vehicle_time_s + 5.0
        v.set_attitude_target(q, HOVER_THRUST)
        worst = 0.0
        while s.vehicle_time_s < t_end:
            s = await v.next_state()
            worst = max(worst, abs(s.position[2] - z_ref))
            thrust = HOVER_THRUST + 0.08 * (z_ref - s.position[2]) - 0.05 * s.velocity[2]
            v.set_attitude_target(q, min(max(thrust, 0.0), 1.0))
        assert worst < 0.3, f"altitude drifted {worst:.3f} m under attitude control"
        assert s.mode == FlightMode.OFFBOARD
        assert abs(s.attitude.roll) < 0.05 and abs(s.attitude.pitch) < 0.05

        # Back to Hold, then DO_REPOSITION to a world point; then everyone lands.
        await v.hold()
        v.stop_setpoints()
        await v.wait_mode(FlightMode.HOLD, 5.0)
        goal = (centre[0], centre[1] - 1.0, 3.5)
        await v.goto(goal)
        await v.wait_position(goal, radius=0.3, timeout=30.0)
        for w in vehicles[1:]:
            await w.hold()
            w.stop_setpoints()
        await asyncio.gather(*(w.land() for w in vehicles))
        await asyncio.gather(*(w.wait_in_air(False, timeout=30.0) for w in vehicles))
