"""Fly the paper's Fig. 6 phase by phase through the scripting API.

    python examples/scripted_hunt.py [--inprocess] [--out DIR]

Takes off, flies to the start points, hunts, lands, and prints what happened.
Without --inprocess it starts the zenoh router, the world and four vehicle
processes and flies them over MAVLink, exactly as `uav-hunt run fig6` does.
"""

from __future__ import annotations

import argparse
import asyncio
from pathlib import Path

from mission import api


async def main(mode: str, out: Path) -> int:
    async with api.connect("fig6", mode=mode, out_dir=out, plots=False) as m:
        await m.takeoff(2.0)
        print("airborne:", ", ".join(f"{h.sysid}@{h.position[2]:.1f} m" for h in m.hunters))
        await m.fly_to_starts()
        print("at the start points")
        captured = await m.hunt()
        print("captured" if captured else "not captured")
        await m.land()
    r = m.report
    print(
        f"total path {r['total_path_length_m']:.2f} m, lower bound {r['lower_bound_m']:.2f} m, "
        f"collisions {r['collisions']}; report in {out}/report.json"
    )
    return 0 if captured else 1


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--inprocess", action="store_true")
    ap.add_argument("--out", type=Path, default=Path("runs/scripted_hunt"))
    a = ap.parse_args()
    raise SystemExit(asyncio.run(main("inprocess" if a.inprocess else "sitl", a.out)))
