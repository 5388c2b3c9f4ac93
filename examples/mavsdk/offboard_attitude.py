#!/usr/bin/env python3
"""Offboard attitude control: arm, climb on thrust alone, roll 15 degrees, level out,
stop offboard (Hold) and land.

    python offboard_attitude.py [udpin://0.0.0.0:14540]
"""

import asyncio
import sys

from mavsdk.asyncio.mavsdk import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.component_type import ComponentType
from mavsdk.plugins.offboard import Attitude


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
        await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.0))
        await offboard.start()
        print("offboard started, climbing at 70 % thrust")
        await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.7))
        async for position in telemetry.subscribe_position():
            if position.relative_altitude_m > 3.0:
                break
        print("rolling 15 deg right")
        await offboard.set_attitude(Attitude(15.0, 0.0, 0.0, 0.5))
        async for euler in telemetry.subscribe_attitude_euler():
            if abs(euler.roll_deg - 15.0) < 1.0:
                break
        roll = euler.roll_deg
        print(f"roll {roll:.1f} deg, levelling")
        await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.5))
        async for euler in telemetry.subscribe_attitude_euler():
            if abs(euler.roll_deg) < 1.0:
                break
        await offboard.stop()
        await action.land()
        async for in_air in telemetry.subscribe_in_air():
            if not in_air:
                break
        print(f"landed; roll reached {roll:.1f} deg")


if __name__ == "__main__":
    url = sys.argv[1] if len(sys.argv) > 1 else "udpin://0.0.0.0:14540"
    try:
        asyncio.run(asyncio.wait_for(main(url), timeout=90))
    except Exception as e:  # one line, non-zero exit
        sys.exit(f"offboard_attitude failed: {type(e).__name__}: {e}")
