"""Console benchmark: does the open console cost the GCS its setpoint rate? And how fast
does the console redraw?

    python bench/bench_console.py [--vehicles 20] [--window 8] [--rounds 2] [--json]

One SITL run (router, world, N vehicle processes at speed 1, as `uav-hunt console` starts
them): the GCS streams position setpoints (each vehicle's own position, 20 Hz) to all N;
windows alternate side by side in the same run: without the console, then with the
console open on the same event loop (headless textual app, 140 x 45, redrawing the fleet
table, map and hunt panel of all N), ``--rounds`` times. Reported per window, pooled over
the vehicles: achieved setpoint rate, median / p99 / max inter-send interval (ms, wall, on
the loop's clock at the moment of sending), and with the console its redraw rate (Hz).
The issue's bar: p99 with the console within 10 % of the p99 without; redraws >= 5 Hz.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gcs.hunt.controller import PositionCommand  # noqa: E402
from mission.console.app import ConsoleApp  # noqa: E402
from mission.run import RunOptions, open_backend  # noqa: E402
from mission.scenario import find_scenario, load_scenario  # noqa: E402
from mission.scenario.schema import scenario_from_dict  # noqa: E402


def fleet_scenario(n: int):
    """fig5's arena and target with n hunters on a 3 m grid, speed 1."""
    d = load_scenario(find_scenario("fig5")).to_dict()
    homes = [[-9.0 + 3.0 * (i % 7), -9.0 + 3.0 * (i // 7)] for i in range(n)]
    d["vehicles"] = {"count": n, "homes": homes, "starts": [[*h, 3.0] for h in homes],
                     "params": {}}
    d["speed_factor"] = 1.0
    d["formation"] = {"shape": "tetrahedron", "size": 1.0} if n == 4 else {"shape": "auto",
                                                                         "size": 3.0}
    return scenario_from_dict(d, f"<bench {n} vehicles>")


def percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, max(0, math.ceil(q / 100.0 * len(s)) - 1))]


class KeepOpen:
    """The backend, for the console, minus close(): the bench closes it at the end."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    async def close(self) -> None:
        pass


def intervals(backend, t0: float, t1: float) -> tuple[list[float], list[float]]:
    out, rates = [], []
    for v in backend.fleet:
        times = [t for t in v.setpoint_send_times() if t0 <= t <= t1]
        out += [(b - a) * 1000.0 for a, b in zip(times, times[1:], strict=False)]
        if len(times) > 1:
            rates.append((len(times) - 1) / (times[-1] - times[0]))
    return out, rates


async def window(backend, scenario, seconds: float, console: bool) -> dict:
    loop = asyncio.get_running_loop()
    redraw = None
    if console:
        options = RunOptions(out_dir=Path(tempfile.mkdtemp()), mode="sitl", plots=False)
        app = ConsoleApp(scenario, options, backend=KeepOpen(backend))
        async with app.run_test(headless=True, size=(140, 45)) as pilot:
            while not app.ready.is_set():
                await pilot.pause(0.05)
            await asyncio.sleep(1.0)  # settle
            t0 = loop.time()
            n0 = len(app.redraw_times)
            first = app.redraw_times[-1] if app.redraw_times else t0
            await asyncio.sleep(seconds)
            t1 = loop.time()
            times = list(app.redraw_times)
            redraw = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else 0.0
            del n0, first
    else:
        await asyncio.sleep(1.0)
        t0 = loop.time()
        await asyncio.sleep(seconds)
        t1 = loop.time()
    iv, rates = intervals(backend, t0, t1)
    return {
        "console": console,
        "vehicles": len(backend.sysids),
        "achieved_hz": statistics.mean(rates),
        "min_vehicle_hz": min(rates),
        "median_ms": statistics.median(iv),
        "p99_ms": percentile(iv, 99),
        "max_ms": max(iv),
        "redraw_hz": redraw,
    }


async def run(n: int, seconds: float, rounds: int) -> list[dict]:
    scenario = fleet_scenario(n)
    out = Path(tempfile.mkdtemp(prefix="bench-console-"))
    backend = await open_backend(scenario, RunOptions(out_dir=out, mode="sitl", plots=False))
    try:
        hunters = backend.hunters()
        cmds = {h.sysid: PositionCommand(h.position, h.velocity * 0, h.velocity * 0, None)
                for h in hunters}
        backend.command(cmds)  # the Fleet streams them at its position rate until stopped
        results = []
        for _ in range(rounds):
            results.append(await window(backend, scenario, seconds, console=False))
            results.append(await window(backend, scenario, seconds, console=True))
        return results
    finally:
        await backend.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--vehicles", type=int, default=20)
    ap.add_argument("--window", type=float, default=8.0, help="wall seconds per window")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    results = asyncio.run(run(args.vehicles, args.window, args.rounds))
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(f"{'N':>3} {'console':>8} {'achieved':>9} {'min veh':>8} {'median':>8} {'p99':>8} "
          f"{'max':>8} {'redraw':>7}")
    for r in results:
        redraw = "-" if r["redraw_hz"] is None else f"{r['redraw_hz']:5.1f}Hz"
        print(f"{r['vehicles']:3d} {'open' if r['console'] else 'none':>8} "
              f"{r['achieved_hz']:7.2f}Hz {r['min_vehicle_hz']:6.2f}Hz {r['median_ms']:6.2f}ms "
              f"{r['p99_ms']:6.2f}ms {r['max_ms']:6.2f}ms {redraw:>7}")
    off = [r["p99_ms"] for r in results if not r["console"]]
    on = [r["p99_ms"] for r in results if r["console"]]
    print(f"p99 with the console / without: {statistics.mean(on) / statistics.mean(off):.3f}")


if __name__ == "__main__":
    main()
