#!/usr/bin/env python3
"""Offboard position control in local NED, as MAVSDK's example does it: arm, send one
setpoint, start offboard right away, fly two positions, stop offboard and land.

    python offboard_position_ned.py [udpin://0.0.0.0:14540]
"""

import asyncio
import math
import sys

from mavsdk.asyncio.mavsdk import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.component_type import ComponentType
from mavsdk.plugins.offboard import PositionNedYaw

TOLERANCE_M = 0.1


async def fly_to(offboard, telemetry, north: float, east: float, down: float, yaw: float) -> float:
    """Command a position and wait until the drone is within TOLERANCE_M of it."""
    await offboard.set_position_ned(PositionNedYaw(north, east, down, yaw))
    async for pv in telemetry.subscribe_position_velocity_ned():
        p = pv.position
        error = math.dist((p.north_m, p.east_m, p.down_m), (north, east, down))
        if error < TOLERANCE_M and math.hypot(pv.velocity.north_m_s, pv.velocity.east_m_s) < 0.1:
            return error


async def main(url: str) -> None:
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(url)
        drone = await mavsdk.first_autopilot(timeout_s=20.0)
        if drone is None:
            raise RuntimeError(f"no autopilot on {url}")
        action, offboard = ActionAsync(drone), OffboardAsync(drone)
        telemetry = TelemetryAsync(drone)

        async for health in telemetry.subscribe_health():
            if health.is_local_position_ok and health.is_home_position_ok:
                break
        await action.arm()
        # One setpoint, then start: MAVSDK keeps sending the latest setpoint at 20 Hz.
        await offboard.set_position_ned(PositionNedYaw(0.0, 0.0, 0.0, 0.0))
        await offboard.start()
        print("offboard started")
        error = await fly_to(offboard, telemetry, 0.0, 0.0, -5.0, 0.0)
        print(f"at 5 m up, error {error:.3f} m")
        error = await fly_to(offboard, telemetry, 5.0, 0.0, -5.0, 90.0)
        print(f"at 5 m north, error {error:.3f} m")
        await offboard.stop()
        await action.land()
        async for in_air in telemetry.subscribe_in_air():
            if not in_air:
                break
        print(f"landed; final position error {error:.3f} m")


if __name__ == "__main__":
    url = sys.argv[1] if len(sys.argv) > 1 else "udpin://0.0.0.0:14540"
    try:
        asyncio.run(asyncio.wait_for(main(url), timeout=90))
    except Exception as e:  # one line, non-zero exit
        sys.exit(f"offboard_position_ned failed: {type(e).__name__}: {e}")
