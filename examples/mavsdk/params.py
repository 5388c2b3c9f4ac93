#!/usr/bin/env python3
"""Read and change parameters with the param plugin: a float, an integer, and the
full list.

    python params.py [udpin://0.0.0.0:14540]
"""

import asyncio
import sys

from mavsdk.asyncio.mavsdk import Configuration, Mavsdk
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.component_type import ComponentType


async def main(url: str) -> None:
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(url)
        drone = await mavsdk.first_autopilot(timeout_s=20.0)
        if drone is None:
            raise RuntimeError(f"no autopilot on {url}")
        param = ParamAsync(drone)

        before = await param.get_param_float("MPC_XY_CRUISE")
        await param.set_param_float("MPC_XY_CRUISE", 7.5)
        after = await param.get_param_float("MPC_XY_CRUISE")
        print(f"MPC_XY_CRUISE {before:g} -> {after:g}")

        before = await param.get_param_int("COM_OBL_RC_ACT")
        await param.set_param_int("COM_OBL_RC_ACT", 4)
        after = await param.get_param_int("COM_OBL_RC_ACT")
        print(f"COM_OBL_RC_ACT {before} -> {after}")

        everything = await param.get_all_params()
        print(
            f"{len(everything.int_params)} int and {len(everything.float_params)} float parameters"
        )


if __name__ == "__main__":
    url = sys.argv[1] if len(sys.argv) > 1 else "udpin://0.0.0.0:14540"
    try:
        asyncio.run(asyncio.wait_for(main(url), timeout=60))
    except Exception as e:  # one line, non-zero exit
        sys.exit(f"params failed: {type(e).__name__}: {e}")
