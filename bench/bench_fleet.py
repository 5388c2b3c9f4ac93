"""Fleet benchmark: achieved setpoint rate and jitter of the GCS loop with 16 to 64 vehicles.

    python bench/bench_fleet.py [--counts 16,32,64] [--first-instance 20] [--window 6]
                                [--standin] [--default-rates] [--json]

For each fleet size N, N `uav-vehicle` processes (instances first..first+N-1,
speed factor 1, no zenoh, bound to 127.0.1.1 so that more than 40 instances fit:
on one address PX4's port plan overlaps from instance 40 on, 14540+i = 14580+i-40)
stream telemetry to one Fleet listening on 127.0.0.1 (the rates a run asks for,
``GCS_MESSAGE_RATES``, unless ``--default-rates``); the Fleet streams position
setpoints at 20 Hz to all of them, then attitude setpoints at 50 Hz, for a window
each. ``--standin``: the vehicles are ONE stand-in process hosting all N
(bench/fleet_standin.py: the emulator's own vehicles, stepped by one loop), for
machines that cannot run N vehicle processes. Reported per phase, pooled over the
vehicles: achieved rate, median / p99 / max inter-send interval (ms, wall, taken on
the event loop's clock at the moment of sending), p99 of the deviation from the
nominal period, telemetry frames received per second (decoded + skipped undecoded),
the GCS process's CPU share, how fast the vehicles actually ran (sim s per wall s,
from their telemetry timestamps: on a loaded machine they slow down), and the
vehicle side's CPU share and RSS (per vehicle process; the stand-in's in total).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gcs.fleet import Fleet, q_ned_from_euler  # noqa: E402
from mission.backends.mavlink import GCS_MESSAGE_RATES  # noqa: E402

SPEED = 1.0
VEHICLE_HOST = "127.0.1.1"


def start_standin(first: int, count: int) -> list[subprocess.Popen]:
    return [subprocess.Popen(
        [sys.executable, str(ROOT / "bench" / "fleet_standin.py"), "--first-instance",
         str(first), "--count", str(count), "--speed", str(SPEED), "--bind", VEHICLE_HOST],
        cwd=ROOT,
    )]


def proc_cpu_rss(procs: list[subprocess.Popen]) -> tuple[float, float]:
    """CPU seconds (user + system) so far, summed, and the mean RSS (MB) of the processes."""
    tick = os.sysconf("SC_CLK_TCK")
    cpu, rss = 0.0, []
    for p in procs:
        try:
            fields = Path(f"/proc/{p.pid}/stat").read_text().rsplit(")", 1)[1].split()
            cpu += (int(fields[11]) + int(fields[12])) / tick
            for line in Path(f"/proc/{p.pid}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    rss.append(int(line.split()[1]) / 1024.0)
        except (OSError, IndexError, ValueError):
            continue
    return cpu, statistics.mean(rss) if rss else float("nan")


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
                    "--bind",
                    VEHICLE_HOST,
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


async def phase(fleet: Fleet, kind: str, rate_hz: float, window: float,
                procs: list[subprocess.Popen]) -> dict:
    loop = asyncio.get_running_loop()
    for v in fleet:
        s = v.state
        if kind == "position":
            v.set_position_target(s.position, yaw_enu=0.0)
        else:
            v.set_attitude_target(q_ned_from_euler(0.0, 0.0, 0.0), 0.0)
    # Let the streams settle, then measure a window (a wall-clock deadline: nothing to await).
    await asyncio.sleep(0.5)
    rx0 = {v.sysid: _frames_in(v.link_stats) for v in fleet}
    vt0 = {v.sysid: v.state.vehicle_time_s for v in fleet}
    vcpu0, _ = proc_cpu_rss(procs)
    cpu0, t0 = time.process_time(), loop.time()
    await asyncio.sleep(window)
    cpu1, t1 = time.process_time(), loop.time()
    vcpu1, vrss = proc_cpu_rss(procs)
    rx = sum(_frames_in(v.link_stats) - rx0[v.sysid] for v in fleet)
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
        "vehicle_processes": len(procs),
        "vehicle_cpu_per_process": (vcpu1 - vcpu0) / (t1 - t0) / max(len(procs), 1),
        "vehicle_rss_mb": vrss,
    }


def _frames_in(stats: dict[str, int]) -> int:
    return stats.get("rx", 0) + stats.get("skipped", 0)


async def run(count: int, first: int, window: float, standin: bool,
              default_rates: bool) -> list[dict]:
    procs = start_standin(first, count) if standin else start_vehicles(first, count)
    rates = None if default_rates else GCS_MESSAGE_RATES
    try:
        async with Fleet(count=count, first_instance=first, speed_factor=SPEED,
                         message_rates=rates) as fleet:
            await fleet.wait_connected(60.0)
            return [
                await phase(fleet, "position", fleet.config.position_rate_hz, window, procs),
                await phase(fleet, "attitude", fleet.config.attitude_rate_hz, window, procs),
            ]
    finally:
        stop_vehicles(procs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--counts", default="16,32,64", help="fleet sizes, comma separated")
    ap.add_argument("--standin", action="store_true",
                    help="one stand-in process hosts all vehicles (bench/fleet_standin.py)")
    ap.add_argument("--default-rates", action="store_true",
                    help="the vehicles' default telemetry, not the rates a run asks for")
    ap.add_argument("--first-instance", type=int, default=20, help="first SITL instance (0..249)")
    ap.add_argument("--window", type=float, default=6.0, help="wall seconds measured per stream")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args()
    counts = [int(c) for c in args.counts.split(",")]
    if args.first_instance < 0 or args.first_instance + max(counts) - 1 > 249:
        ap.error("instances must stay within 0..249")
    results = []
    for n in counts:
        results += asyncio.run(run(n, args.first_instance, args.window, args.standin,
                                   args.default_rates))
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(
        f"{'N':>3} {'stream':>8} {'nominal':>8} {'achieved':>9} {'median':>8} {'p99':>7} "
        f"{'max':>7} {'p99 jit':>8} {'rx/s':>7} {'gcs cpu':>8} {'veh K':>6} "
        f"{'veh cpu':>8} {'veh MB':>7}"
    )
    if args.standin:
        print("(vehicles: ONE stand-in process hosting all of them, bench/fleet_standin.py)")
    for r in results:
        print(
            f"{r['vehicles']:3d} {r['stream']:>8} {r['nominal_hz']:6.0f}Hz "
            f"{r['achieved_hz']:7.2f}Hz "
            f"{r['median_ms']:6.2f}ms {r['p99_ms']:5.2f}ms {r['max_ms']:5.2f}ms "
            f"{r['p99_jitter_ms']:6.2f}ms {r['telemetry_rx_per_s']:7.0f} {r['gcs_cpu']:7.0%} "
            f"{r['vehicle_speed']:6.2f} {r['vehicle_cpu_per_process']:7.1%} "
            f"{r['vehicle_rss_mb']:7.1f}"
        )


if __name__ == "__main__":
    main()
