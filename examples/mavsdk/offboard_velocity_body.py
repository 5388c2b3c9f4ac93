#!/usr/bin/env python3
"""Offboard velocity control in the body frame: take off, fly forward, then turn while
flying forward (a circle), stop offboard and land.

    python offboard_velocity_body.py [udpin://0.0.0.0:14540]
"""

import asyncio
import math
import sys

from mavsdk.asyncio.mavsdk import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.component_type import ComponentType
from mavsdk.plugins.offboard import VelocityBodyYawspeed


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
        await action.takeoff()
        async for position in telemetry.subscribe_position():
            if position.relative_altitude_m > 2.0:
                break

        await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        await offboard.start()
        print("offboard started, flying forward at 2 m/s")
        await offboard.set_velocity_body(VelocityBodyYawspeed(2.0, 0.0, 0.0, 0.0))
        async for v in telemetry.subscribe_velocity_ned():
            speed = math.hypot(v.north_m_s, v.east_m_s)
            if speed > 1.9:
                break
        print(f"ground speed {speed:.2f} m/s, now turning at 30 deg/s")
        start = await telemetry.heading()
        await offboard.set_velocity_body(VelocityBodyYawspeed(2.0, 0.0, 0.0, 30.0))
        async for heading in telemetry.subscribe_heading():
            turned = (heading.heading_deg - start.heading_deg) % 360.0
            if 90.0 <= turned < 180.0:
                break
        print(f"turned {turned:.0f} deg")
        await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        await offboard.stop()
        await action.land()
        async for in_air in telemetry.subscribe_in_air():
            if not in_air:
                break
        print(f"landed; top ground speed {speed:.2f} m/s")


if __name__ == "__main__":
    url = sys.argv[1] if len(sys.argv) > 1 else "udpin://0.0.0.0:14540"
    try:
        asyncio.run(asyncio.wait_for(main(url), timeout=90))
    except Exception as e:  # one line, non-zero exit
        sys.exit(f"offboard_velocity_body failed: {type(e).__name__}: {e}")
