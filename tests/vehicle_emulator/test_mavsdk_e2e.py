"""MAVSDK (the native 4.x binding) flies an emulated vehicle exactly as it flies PX4 SITL."""

from __future__ import annotations

import asyncio
import math

import pytest
from mavsdk.asyncio.mavsdk import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.component_type import ComponentType
from mavsdk.plugins.offboard import PositionNedYaw
from mavsdk.plugins.telemetry import FlightMode, LandedState

SPEED = 4.0  # simulation speed factor; MAVSDK's own timeouts stay in wall time


async def first(gen, pred, timeout):
    """The first item of an async generator that satisfies pred, within timeout (wall s)."""

    async def scan():
        async for item in gen:
            if pred(item):
                return item

    return await asyncio.wait_for(scan(), timeout)


@pytest.mark.timeout(120)
async def test_mavsdk_takeoff_offboard_land(processes):
    processes.vehicle(0, speed=SPEED)
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as sdk:
        await sdk.add_any_connection("udpin://127.0.0.1:14540")
        system = await sdk.first_autopilot(timeout_s=15.0)
        assert system is not None, "MAVSDK saw no autopilot"
        tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)

        health = await first(tel.subscribe_health(), lambda h: h.is_armable, 10)
        assert health.is_local_position_ok and health.is_global_position_ok
        assert health.is_home_position_ok
        assert health.is_gyrometer_calibration_ok and health.is_accelerometer_calibration_ok
        assert health.is_magnetometer_calibration_ok
        assert await first(tel.subscribe_flight_mode(), lambda m: True, 5) == FlightMode.HOLD

        await act.set_takeoff_altitude(5.0)
        assert await act.get_takeoff_altitude() == pytest.approx(5.0)
        await act.arm()
        await first(tel.subscribe_armed(), bool, 5)
        await act.takeoff()
        await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.TAKEOFF, 5)
        # Takeoff ends in Hold at the takeoff altitude.
        await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 20)
        await asyncio.sleep(4.0 / SPEED)
        pos = await first(tel.subscribe_position(), lambda p: True, 5)
        assert pos.relative_altitude_m == pytest.approx(5.0, abs=0.3)
        assert await first(tel.subscribe_in_air(), lambda a: True, 5) is True

        # Offboard as MAVSDK's example does it: one setpoint, then start at once (PX4
        # only asks that a setpoint arrived within COM_OF_LOSS_T).
        await off.set_position_ned(PositionNedYaw(3.0, 0.0, -5.0, 0.0))
        await off.start()
        await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 5)
        peak = -math.inf
        settled = None

        async def watch():
            nonlocal peak, settled
            async for pv in tel.subscribe_position_velocity_ned():
                peak = max(peak, pv.position.north_m)
                settled = pv

        watcher = asyncio.ensure_future(watch())
        await asyncio.sleep(10.0 / SPEED)  # 10 s of simulation time
        watcher.cancel()
        assert peak < 3.0 * 1.10, f"overshoot {peak - 3.0:.3f} m"
        p = settled.position
        assert math.dist((p.north_m, p.east_m, p.down_m), (3.0, 0.0, -5.0)) < 0.2

        await act.land()
        await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.LAND, 5)
        await first(tel.subscribe_landed_state(), lambda s: s == LandedState.LANDING, 5)
        await first(tel.subscribe_landed_state(), lambda s: s == LandedState.ON_GROUND, 30)
        # Auto-disarm COM_DISARM_LAND (2 s) after touchdown.
        await first(tel.subscribe_armed(), lambda a: not a, 10)


@pytest.mark.timeout(60)
async def test_mavsdk_offboard_started_disarmed_flies_once_armed(processes):
    """PX4 takes Offboard while disarmed (the intent is kept) and arming then flies it."""
    processes.vehicle(1, speed=SPEED)
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as sdk:
        await sdk.add_any_connection("udpin://127.0.0.1:14541")
        system = await sdk.first_autopilot(timeout_s=15.0)
        assert system is not None, "MAVSDK saw no autopilot"
        tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
        await first(tel.subscribe_health(), lambda h: h.is_armable, 10)
        await off.set_position_ned(PositionNedYaw(1.0, 2.0, -3.0, 0.0))
        await off.start()
        await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 5)
        assert await first(tel.subscribe_armed(), lambda a: True, 5) is False
        await act.arm()

        def there(pv):
            p = pv.position
            return math.dist((p.north_m, p.east_m, p.down_m), (1.0, 2.0, -3.0)) < 0.2

        pv = await first(tel.subscribe_position_velocity_ned(), there, 30)
        assert -pv.position.down_m == pytest.approx(3.0, abs=0.2)
        assert await first(tel.subscribe_flight_mode(), lambda m: True, 5) == FlightMode.OFFBOARD
