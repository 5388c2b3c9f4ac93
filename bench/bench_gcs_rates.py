"""What asking for only the telemetry the hunt reads saves the GCS and the vehicles: their
CPU shares with 4 vehicles at speed 4, with PX4's onboard default streams against GCS_MESSAGE_RATES
(mission/backends/mavlink.py, sent with SET_MESSAGE_INTERVAL at connect).

    python bench/bench_gcs_rates.py [--speed 4] [--count 4] [--window 10]

Each configuration: fresh vehicle processes (no zenoh), a Fleet streaming 20 Hz position
setpoints to all of them, then the GCS process's CPU and the vehicle processes' mean CPU
(from /proc: Linux) over ``--window`` wall seconds, and the telemetry frames the GCS
received per second. Run it alone: it binds PX4 SITL's ports.
"""

from __future__ import annotations

import argparse
import asyncio
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_fleet import proc_cpu_rss  # noqa: E402

from gcs.fleet import Fleet  # noqa: E402
from mission.backends.mavlink import GCS_MESSAGE_RATES  # noqa: E402


def start_vehicles(count: int, speed: float) -> list[subprocess.Popen]:
    return [
        subprocess.Popen(
            [sys.executable, "-m", "vehicle_emulator", "--instance", str(i), "--speed", str(speed),
             f"--home={3.0 * i},0", "--no-world", "--log-level", "ERROR"],
            cwd=ROOT,
        )
        for i in range(count)
    ]


def received(fleet: Fleet) -> int:
    """Frames that reached the GCS: decoded ones and those skipped undecoded (not read)."""
    return sum(v.link_stats.get("rx", 0) + v.link_stats.get("skipped", 0) for v in fleet)


async def measure(
    count: int, speed: float, window: float, rates: dict | None
) -> tuple[float, float, float]:
    procs = start_vehicles(count, speed)
    try:
        async with Fleet(count=count, speed_factor=speed, message_rates=rates) as fleet:
            await fleet.wait_connected(timeout=30)
            for v in fleet:
                p = v.state.position
                v.set_position_target((p[0], p[1], p[2] + 1.0))
            await asyncio.sleep(2.0)  # the requested rates take effect
            frames0 = received(fleet)
            cpu0, wall0 = time.process_time(), time.monotonic()
            vcpu0 = proc_cpu_rss(procs)[0]
            await asyncio.sleep(window)
            wall = time.monotonic() - wall0
            cpu = (time.process_time() - cpu0) / wall
            vcpu = (proc_cpu_rss(procs)[0] - vcpu0) / wall / count
            frames = (received(fleet) - frames0) / window
            return cpu, vcpu, frames
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=10)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=4.0)
    ap.add_argument("--count", type=int, default=4)
    ap.add_argument("--window", type=float, default=10.0)
    args = ap.parse_args()
    results = {}
    for label, rates in (("PX4 default streams", None), ("GCS_MESSAGE_RATES", GCS_MESSAGE_RATES)):
        cpu, vcpu, frames = asyncio.run(measure(args.count, args.speed, args.window, rates))
        results[label] = cpu, vcpu
        print(f"{label:<20} GCS CPU {100 * cpu:5.1f} %, each vehicle {100 * vcpu:5.1f} % of a "
              f"core, {frames:7.0f} frames received/s")
    (a, va), (b, vb) = results.values()
    print(f"ratio default / reduced: GCS {a / b:.2f}, vehicle {va / vb:.2f} "
          f"({args.count} vehicles at speed {args.speed:g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
