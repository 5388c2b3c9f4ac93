"""Build a scenario in code (six hunters, an octahedron, a target on a waypoint loop) and
compare both control modes on it, in-process.

    python examples/custom_scenario.py [--out DIR]
"""

from __future__ import annotations

import argparse
import asyncio
from pathlib import Path

from mission import api
from mission.scenario import scenario_from_dict

SCENARIO = {
    "name": "hexa-patrol",
    "description": "six hunters encircle a target patrolling a square at 6 m",
    "seed": 7,
    "speed_factor": 4.0,
    "time_limit_s": 40.0,
    "arena": {"bounds": {"lower": [-12, -12, 0], "upper": [12, 12, 14]}},
    "vehicles": {
        "count": 6,
        "homes": [[6, 0], [3, 5], [-3, 5], [-6, 0], [-3, -5], [3, -5]],
        "starts": [[6, 0, 4], [3, 5, 5], [-3, 5, 4], [-6, 0, 5], [-3, -5, 4], [3, -5, 5]],
    },
    "target": {
        "motion": "waypoints",
        "speed": 0.2,
        "waypoints": [[1, 1, 6], [-1, 1, 6], [-1, -1, 6], [1, -1, 6]],
    },
    "obstacles": [
        {"id": "mast", "kind": "cylinder", "centre": [4, 4], "radius": 0.4, "height": 12}
    ],
    "formation": {"shape": "octahedron", "size": 1.2},
}


async def main(out: Path) -> int:
    scenario = scenario_from_dict(SCENARIO, "examples/custom_scenario.py")
    ok = True
    for control in ("position", "attitude"):
        async with api.connect(
            scenario, mode="inprocess", control=control, out_dir=out / control, plots=False
        ) as m:
            await m.takeoff()
            await m.fly_to_starts()
            await m.hunt()
            await m.land()
        r = m.report
        ok &= bool(r["captured"]) and r["collisions"] == 0
        print(
            f"{control:>8}: captured {r['captured']}, capture time {r['capture_time_s']}, "
            f"tracking error {r['mean_tracking_error_m']}, collisions {r['collisions']}"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("runs/custom_scenario"))
    raise SystemExit(asyncio.run(main(ap.parse_args().out)))
