#!/usr/bin/env python3
"""Subscribe to position, attitude, battery, flight mode and health; print the first
update of each and exit.

    python telemetry.py [udpin://0.0.0.0:14540]
"""

import asyncio
import sys

from mavsdk.asyncio.mavsdk import Configuration, Mavsdk
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.component_type import ComponentType


async def first(updates):
    async for item in updates:
        return item


async def main(url: str) -> None:
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(url)
        drone = await mavsdk.first_autopilot(timeout_s=20.0)
        if drone is None:
            raise RuntimeError(f"no autopilot on {url}")
        telemetry = TelemetryAsync(drone)
        position, attitude, battery, mode, health = await asyncio.gather(
            first(telemetry.subscribe_position()),
            first(telemetry.subscribe_attitude_euler()),
            first(telemetry.subscribe_battery()),
            first(telemetry.subscribe_flight_mode()),
            first(telemetry.subscribe_health()),
        )
        print(
            f"position {position.latitude_deg:.6f} {position.longitude_deg:.6f} "
            f"{position.relative_altitude_m:.2f} m"
        )
        a = attitude
        print(f"attitude roll {a.roll_deg:.1f} pitch {a.pitch_deg:.1f} yaw {a.yaw_deg:.1f}")
        print(f"battery {battery.voltage_v:.2f} V {battery.remaining_percent:.0f} %")
        print(f"flight mode {mode.name}")
        h = health
        print(f"health armable {h.is_armable} global position ok {h.is_global_position_ok}")


if __name__ == "__main__":
    url = sys.argv[1] if len(sys.argv) > 1 else "udpin://0.0.0.0:14540"
    try:
        asyncio.run(asyncio.wait_for(main(url), timeout=60))
    except Exception as e:  # one line, non-zero exit
        sys.exit(f"telemetry failed: {type(e).__name__}: {e}")
