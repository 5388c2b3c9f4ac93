"""Do the three run modes agree? The paper's figures in SITL, in-process and external mode.

    python bench/bench_modes.py [--figures fig4,fig5,fig6,fig7] [--out runs/bench_modes]

SITL: `uav-hunt run FIG` (router, world, vehicle processes, GCS over MAVLink and zenoh).
In-process: `uav-hunt run FIG --inprocess` (same models and strategy in lockstep).
External: emulators started first as if they were PX4 SITL, then `uav-hunt run FIG
--external`. Prints captured, capture time and total path length of each, and each
mode's length as a ratio of the SITL one (the issue asks for agreement within 5 %).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mission.scenario import find_scenario, load_scenario  # noqa: E402


def run(fig: str, out: Path, *extra: str) -> dict:
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "mission",
            "run",
            fig,
            "--out",
            str(out),
            "--json",
            "--no-plots",
            *extra,
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if r.returncode not in (0, 1):
        raise RuntimeError(f"{fig} {extra}: {r.stderr.strip()}")
    return json.loads(r.stdout)


def run_external(fig: str, out: Path) -> dict:
    scenario = load_scenario(find_scenario(fig))
    vehicles = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "vehicle_emulator",
                "--instance",
                str(i),
                f"--home={h[0]},{h[1]}",
                "--speed",
                str(scenario.speed_factor),
                "--no-world",
                "--log-level",
                "WARNING",
            ],
            cwd=ROOT,
        )
        for i, h in enumerate(scenario.vehicles.homes)
    ]
    try:
        return run(fig, out, "--external")
    finally:
        for v in vehicles:
            v.terminate()
        for v in vehicles:
            v.wait(10)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", default="fig4,fig5,fig6,fig7")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_modes"))
    a = ap.parse_args()
    print(
        f"{'figure':<7} {'mode':<10} {'captured':>8} {'capture s':>9} {'length m':>9} {'/ SITL':>7}"
    )
    for fig in a.figures.split(","):
        results = {
            "sitl": run(fig, a.out / fig / "sitl"),
            "inprocess": run(fig, a.out / fig / "inprocess", "--inprocess"),
            "external": run_external(fig, a.out / fig / "external"),
        }
        ref = results["sitl"]["total_path_length_m"]
        for mode, r in results.items():
            ct = r["capture_time_s"]
            print(
                f"{fig:<7} {mode:<10} {str(r['captured']):>8} "
                f"{'-' if ct is None else f'{ct:.2f}':>9} {r['total_path_length_m']:9.2f} "
                f"{r['total_path_length_m'] / ref:7.3f}"
            )


if __name__ == "__main__":
    main()
