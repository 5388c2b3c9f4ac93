#!/usr/bin/env python3
"""Upload a four-waypoint square mission around home, fly it, return to launch.

    python mission.py [udpin://0.0.0.0:14540]

A vehicle that refuses the upload makes the script exit non-zero with the reason.
"""

import asyncio
import math
import sys

from mavsdk.asyncio.mavsdk import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.component_type import ComponentType
from mavsdk.plugins.mission import MissionItem, MissionPlan

SIDE_M, ALTITUDE_M, SPEED_M_S = 6.0, 4.0, 3.0


def waypoint(lat: float, lon: float, north: float, east: float) -> MissionItem:
    lat += math.degrees(north / 6378137.0)
    lon += math.degrees(east / (6378137.0 * math.cos(math.radians(lat))))
    return MissionItem(
        latitude_deg=lat,
        longitude_deg=lon,
        relative_altitude_m=ALTITUDE_M,
        speed_m_s=SPEED_M_S,
        is_fly_through=True,
        acceptance_radius_m=0.5,
    )


async def main(url: str) -> None:
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(url)
        drone = await mavsdk.first_autopilot(timeout_s=20.0)
        if drone is None:
            raise RuntimeError(f"no autopilot on {url}")
        action, mission = ActionAsync(drone), MissionAsync(drone)
        telemetry = TelemetryAsync(drone)

        async for health in telemetry.subscribe_health():
            if health.is_global_position_ok and health.is_home_position_ok:
                break
        home = await telemetry.home()
        corners = [(SIDE_M, 0.0), (SIDE_M, SIDE_M), (0.0, SIDE_M), (0.0, 0.0)]
        plan = MissionPlan(
            [waypoint(home.latitude_deg, home.longitude_deg, n, e) for n, e in corners]
        )
        await mission.set_return_to_launch_after_mission(True)
        await mission.upload_mission(plan)
        print(f"uploaded {len(plan.mission_items)} waypoints")

        await action.arm()
        await mission.start_mission()
        async for progress in mission.subscribe_mission_progress():
            print(f"mission progress {progress.current}/{progress.total}")
            if progress.total and progress.current == progress.total:
                break
        async for armed in telemetry.subscribe_armed():
            if not armed:
                break
        print(f"mission finished: {progress.current}/{progress.total} items, landed at home")


if __name__ == "__main__":
    url = sys.argv[1] if len(sys.argv) > 1 else "udpin://0.0.0.0:14540"
    try:
        asyncio.run(asyncio.wait_for(main(url), timeout=120))
    except Exception as e:  # one line, non-zero exit
        sys.exit(f"mission failed: {type(e).__name__}: {e}")
