"""Console benchmark: does the open console cost the GCS its setpoint rate? And how fast
does the console redraw?

    flock /tmp/sitl.lock python bench/bench_console.py [--vehicles 20] [--window 8] \
        [--rounds 2] [--json]

One SITL run (router, world, N vehicle processes at speed 1, as `uav-hunt console` starts
them), its backend opened by the console's own ground station: a ConsoleSession on its
loop in a process of its own (``GcsProcess``), as `uav-hunt console` runs it (``--thread``:
in a thread of the console's process, ``GcsThread``, to measure what the GIL costs). The
GCS streams position
setpoints (each vehicle's own position, at the Fleet's position rate) to all N; windows
alternate side by side in the same run, ``--rounds`` times:

- ``none``: no console: the GCS streams and publishes no views, the console's side idles
  (what `uav-hunt run` does);
- ``open``: the console open on that GCS: a real ``ConsoleApp`` under
  ``App.run_test(headless=True)`` (140 x 45) in the bench's process, showing the views the
  GCS publishes (fleet table of all N, map, hunt panel, event log).

Reported per window, pooled over the vehicles: achieved setpoint rate (mean and slowest
vehicle), median / p99 / max inter-send interval (ms, wall, stamped by the GCS loop at the
moment of sending), the bench process's CPU (% of one core: the console, and the GCS when
it is a thread) and, with the console, its redraw
rate (new views shown per second). The issue's bar: p99 with the console within 10 % of
the p99 without; redraws >= 5 Hz.
"""

from __future__ import annotations

import argparse
import asyncio
import importlib
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gcs.hunt.controller import PositionCommand  # noqa: E402
from mission.console.app import ConsoleApp  # noqa: E402
from mission.console.session import (  # noqa: E402
    ConsoleSession,
    GcsHost,
    GcsProcess,
    GcsThread,
)
from mission.run import RunOptions  # noqa: E402
from mission.scenario import find_scenario, load_scenario  # noqa: E402
from mission.scenario.schema import scenario_from_dict  # noqa: E402

SIZE = (140, 45)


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


async def send_times(session: ConsoleSession) -> list[list[float]]:
    """Each vehicle's setpoint send times (read on the GCS loop, where they are written)."""
    assert session.backend is not None
    fleet = session.backend.inner.fleet  # type: ignore[attr-defined]  # MavlinkBackend's
    return [list(v.setpoint_send_times()) for v in fleet]


async def stream_holds(session: ConsoleSession) -> None:
    """Every vehicle streams a position setpoint at where it is (on the GCS loop)."""
    assert session.backend is not None
    cmds = {h.sysid: PositionCommand(h.position, h.velocity * 0, h.velocity * 0, None)
            for h in session.backend.hunters()}
    session.backend.command(cmds)  # the Fleet streams them at its position rate until stopped


def probe(name: str):
    """One of the functions above, from this file imported by its name (bench_console): the
    GCS process unpickles it by reference, where ``__main__`` is another program."""
    return getattr(importlib.import_module(Path(__file__).stem), name)


def intervals(times: list[list[float]], t0: float, t1: float) -> tuple[list[float], list[float]]:
    out, rates = [], []
    for vt in times:
        ts = [t for t in vt if t0 <= t <= t1]
        out += [(b - a) * 1000.0 for a, b in zip(ts, ts[1:], strict=False)]
        if len(ts) > 1:
            rates.append((len(ts) - 1) / (ts[-1] - ts[0]))
    return out, rates


async def measure(seconds: float) -> tuple[float, float, float]:
    """(t0, t1, CPU % of one core) of a window of ``seconds`` on the monotonic clock (the
    loops' clock)."""
    t0, c0 = time.monotonic(), time.process_time()
    await asyncio.sleep(seconds)
    t1, c1 = time.monotonic(), time.process_time()
    return t0, t1, 100.0 * (c1 - c0) / (t1 - t0)


async def window(gcs: GcsHost, scenario, seconds: float, console: bool) -> dict:
    redraw = None
    gcs.publishing = console
    if console:
        options = RunOptions(out_dir=Path(tempfile.mkdtemp()), mode="sitl", plots=False)
        app = ConsoleApp(scenario, options, gcs=gcs)
        async with app.run_test(headless=True, size=SIZE):
            await app.ready.wait()
            await asyncio.sleep(1.0)  # settle
            n0 = len(app.redraw_times)
            t0, t1, cpu = await measure(seconds)
            times = [t for t in app.redraw_times if t0 <= t <= t1]
            assert len(app.redraw_times) - n0 >= len(times) - 1  # the deque held the window
            redraw = (len(times) - 1) / (t1 - t0) if len(times) > 1 else 0.0
    else:
        await asyncio.sleep(1.0)
        t0, t1, cpu = await measure(seconds)
    iv, rates = intervals(await gcs.call(probe("send_times")), t0, t1)
    return {
        "console": console,
        "vehicles": len(scenario.sysids),
        "achieved_hz": statistics.mean(rates),
        "min_vehicle_hz": min(rates),
        "median_ms": statistics.median(iv),
        "p99_ms": percentile(iv, 99),
        "max_ms": max(iv),
        "cpu_pct": cpu,
        "redraw_hz": redraw,
    }


async def run(n: int, seconds: float, rounds: int, thread: bool) -> list[dict]:
    scenario = fleet_scenario(n)
    options = RunOptions(out_dir=Path(tempfile.mkdtemp(prefix="bench-console-")), mode="sitl",
                         plots=False)
    gcs: GcsHost
    if thread:
        gcs = GcsThread(ConsoleSession(scenario, options, lambda text, style: None))
    else:
        gcs = GcsProcess(scenario, options)
    gcs.start()
    try:
        await gcs.call("open")  # router, world and the N vehicles, started by the GCS
        await gcs.call(probe("stream_holds"))
        results = []
        for _ in range(rounds):
            results.append(await window(gcs, scenario, seconds, console=False))
            results.append(await window(gcs, scenario, seconds, console=True))
        return results
    finally:
        await gcs.aclose()  # closes the backend: no process left


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--vehicles", type=int, default=20)
    ap.add_argument("--window", type=float, default=8.0, help="wall seconds per window")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--thread", action="store_true",
                    help="the GCS in a thread of the console's process (GcsThread)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    load = os.getloadavg()
    results = asyncio.run(run(args.vehicles, args.window, args.rounds, args.thread))
    off = [r["p99_ms"] for r in results if not r["console"]]
    on = [r["p99_ms"] for r in results if r["console"]]
    ratio = statistics.mean(on) / statistics.mean(off)
    if args.json:
        print(json.dumps({"load_average": load, "windows": results, "p99_ratio": ratio},
                         indent=2))
        return
    print(f"GCS in a {'thread' if args.thread else 'process'}; load average at the start: "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; "
          f"at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'N':>3} {'console':>8} {'achieved':>9} {'min veh':>8} {'median':>8} {'p99':>8} "
          f"{'max':>8} {'cpu':>5} {'redraw':>7}")
    for r in results:
        redraw = "-" if r["redraw_hz"] is None else f"{r['redraw_hz']:5.1f}Hz"
        print(f"{r['vehicles']:3d} {'open' if r['console'] else 'none':>8} "
              f"{r['achieved_hz']:7.2f}Hz {r['min_vehicle_hz']:6.2f}Hz {r['median_ms']:6.2f}ms "
              f"{r['p99_ms']:6.2f}ms {r['max_ms']:6.2f}ms {r['cpu_pct']:4.0f}% {redraw:>7}")
    print(f"p99 with the console / without: {ratio:.3f} (bar: <= 1.10); "
          f"redraws {min(r['redraw_hz'] for r in results if r['console']):.1f} Hz at the "
          "slowest (bar: >= 5 Hz)")


if __name__ == "__main__":
    main()
