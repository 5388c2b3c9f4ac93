"""Fleet benchmark: achieved setpoint rate and jitter of the GCS loop with 4 and 16 vehicles.

    python bench/bench_fleet.py [--counts 4,16] [--first-instance 20] [--window 6] [--json]

For each fleet size N, N `uav-vehicle` processes (instances first..first+N-1,
speed factor 1, no zenoh) stream their default telemetry to one Fleet; the
Fleet streams position setpoints at 20 Hz to all of them, then attitude
setpoints at 50 Hz, for a window each. Reported per phase, pooled over the
vehicles: achieved rate, median / p99 / max inter-send interval (ms, wall,
taken on the event loop's clock at the moment of sending), p99 of the
deviation from the nominal period, telemetry frames received per second, the
GCS process's CPU share, and how fast the vehicles actually ran (sim s per
wall s, from their telemetry timestamps: on a loaded machine they slow down).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gcs.fleet import Fleet, q_ned_from_euler  # noqa: E402

SPEED = 1.0


def start_vehicles(first: int, count: int) -> list[subprocess.Popen]:
    procs = []
    for i in range(count):
        east, north = 3.0 * (i % 4), 3.0 * (i // 4)
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "vehicle_emulator",
                    "--instance",
                    str(first + i),
                    "--speed",
                    str(SPEED),
                    f"--home={east},{north}",
                    "--no-world",
                    "--log-level",
                    "ERROR",
                ],
                cwd=ROOT,
            )
        )
    return procs


def stop_vehicles(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)


def percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, max(0, math.ceil(q / 100.0 * len(s)) - 1))]


async def phase(fleet: Fleet, kind: str, rate_hz: float, window: float) -> dict:
    loop = asyncio.get_running_loop()
    for v in fleet:
        s = v.state
        if kind == "position":
            v.set_position_target(s.position, yaw_enu=0.0)
        else:
            v.set_attitude_target(q_ned_from_euler(0.0, 0.0, 0.0), 0.0)
    # Let the streams settle, then measure a window (a wall-clock deadline: nothing to await).
    await asyncio.sleep(0.5)
    rx0 = {v.sysid: v.link_stats.get("rx", 0) for v in fleet}
    vt0 = {v.sysid: v.state.vehicle_time_s for v in fleet}
    cpu0, t0 = time.process_time(), loop.time()
    await asyncio.sleep(window)
    cpu1, t1 = time.process_time(), loop.time()
    rx = sum(v.link_stats.get("rx", 0) - rx0[v.sysid] for v in fleet)
    sim_rates = [(v.state.vehicle_time_s - vt0[v.sysid]) / (t1 - t0) for v in fleet]
    intervals, rates = [], []
    for v in fleet:
        times = [t for t in v.setpoint_send_times() if t0 <= t <= t1]
        intervals += [(b - a) * 1000.0 for a, b in zip(times, times[1:], strict=False)]
        rates.append((len(times) - 1) / (times[-1] - times[0]))
        v.stop_setpoints()
    period_ms = 1000.0 / (rate_hz * SPEED)
    return {
        "vehicles": len(fleet),
        "stream": kind,
        "nominal_hz": rate_hz,
        "achieved_hz": statistics.mean(rates),
        "min_vehicle_hz": min(rates),
        "median_ms": statistics.median(intervals),
        "p99_ms": percentile(intervals, 99),
        "max_ms": max(intervals),
        "p99_jitter_ms": percentile([abs(i - period_ms) for i in intervals], 99),
        "telemetry_rx_per_s": rx / (t1 - t0),
        "gcs_cpu": (cpu1 - cpu0) / (t1 - t0),
        "vehicle_speed": statistics.mean(sim_rates),
    }


async def run(count: int, first: int, window: float) -> list[dict]:
    procs = start_vehicles(first, count)
    try:
        async with Fleet(count=count, first_instance=first, speed_factor=SPEED) as fleet:
            await fleet.wait_connected(30.0)
            return [
                await phase(fleet, "position", fleet.config.position_rate_hz, window),
                await phase(fleet, "attitude", fleet.config.attitude_rate_hz, window),
            ]
    finally:
        stop_vehicles(procs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--counts", default="4,16", help="fleet sizes, comma separated")
    ap.add_argument("--first-instance", type=int, default=20, help="first SITL instance (0..249)")
    ap.add_argument("--window", type=float, default=6.0, help="wall seconds measured per stream")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args()
    counts = [int(c) for c in args.counts.split(",")]
    if args.first_instance < 0 or args.first_instance + max(counts) - 1 > 249:
        ap.error("instances must stay within 0..249")
    results = []
    for n in counts:
        results += asyncio.run(run(n, args.first_instance, args.window))
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(
        f"{'N':>3} {'stream':>8} {'nominal':>8} {'achieved':>9} {'median':>8} {'p99':>7} "
        f"{'max':>7} {'p99 jit':>8} {'rx/s':>7} {'gcs cpu':>8} {'veh K':>6}"
    )
    for r in results:
        print(
            f"{r['vehicles']:3d} {r['stream']:>8} {r['nominal_hz']:6.0f}Hz "
            f"{r['achieved_hz']:7.2f}Hz "
            f"{r['median_ms']:6.2f}ms {r['p99_ms']:5.2f}ms {r['max_ms']:5.2f}ms "
            f"{r['p99_jitter_ms']:6.2f}ms {r['telemetry_rx_per_s']:7.0f} {r['gcs_cpu']:7.0%} "
            f"{r['vehicle_speed']:6.2f}"
        )


if __name__ == "__main__":
    main()
