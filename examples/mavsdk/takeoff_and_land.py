#!/usr/bin/env python3
"""Arm, take off to MIS_TAKEOFF_ALT, land and wait for the auto-disarm (action plugin).

    python takeoff_and_land.py [udpin://0.0.0.0:14540]

Works the same against PX4 SITL and an emulated vehicle (mavsdk 4.x asyncio API).
"""

import asyncio
import sys

from mavsdk.asyncio.mavsdk import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.component_type import ComponentType


async def main(url: str) -> None:
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(url)
        drone = await mavsdk.first_autopilot(timeout_s=20.0)
        if drone is None:
            raise RuntimeError(f"no autopilot on {url}")
        action, telemetry = ActionAsync(drone), TelemetryAsync(drone)

        async for health in telemetry.subscribe_health():
            if health.is_global_position_ok and health.is_home_position_ok:
                break
        target = await action.get_takeoff_altitude()
        print(f"arming, taking off to {target:.1f} m")
        await action.arm()
        await action.takeoff()
        async for position in telemetry.subscribe_position():
            if position.relative_altitude_m > target - 0.3:
                break
        print(f"reached {position.relative_altitude_m:.2f} m, landing")
        await action.land()
        async for armed in telemetry.subscribe_armed():
            if not armed:
                break
        position = await telemetry.position()
        print(f"landed and disarmed: final altitude {position.relative_altitude_m:.2f} m")


if __name__ == "__main__":
    url = sys.argv[1] if len(sys.argv) > 1 else "udpin://0.0.0.0:14540"
    try:
        asyncio.run(asyncio.wait_for(main(url), timeout=90))
    except Exception as e:  # one line, non-zero exit
        sys.exit(f"takeoff_and_land failed: {type(e).__name__}: {e}")
