"""What the shared simulated world costs a vehicle process as the swarm grows.

    python bench/bench_vehicle_world.py [--counts 4,10,20] [--window 8] [--speed 1] [--json]

For each count N, N `uav-vehicle` processes (instances 20.., on the ground, idle, 3 m apart)
run twice for a window each: once coupled to the world over zenoh (one router hosted here, a
real world process relaying to each vehicle the truth of those near it: each vehicle
publishes its truth at 25 Hz simulation time and reads one relay per world tick), once with
``--no-world``. Reported: the median and max CPU share of one vehicle process (% of a core),
their sum, the world process's share, and, coupled, how fast the vehicles actually ran
(simulation seconds per wall second, from the ``t`` of the truth they publish; below the
speed factor means the machine could not hold it).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_fleet import proc_cpu_rss, stop_vehicles  # noqa: E402

from protocol import keys  # noqa: E402
from protocol.payloads import VehicleTruth, decode  # noqa: E402
from protocol.zenoh_session import ZenohOptions, close_quietly, host_router, open_session  # noqa: E402

ARENA = "bench-world"
FIRST = 20


def start(count: int, speed: float, endpoint: str | None) -> list[subprocess.Popen]:
    procs = []
    for i in range(count):
        east, north = 3.0 * (i % 5), 3.0 * (i // 5)  # 3 m apart: neighbours, no contact
        world = ["--arena", ARENA, "--zenoh-connect", endpoint] if endpoint else ["--no-world"]
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "vehicle_emulator", "--instance", str(FIRST + i),
             "--speed", str(speed), f"--home={east},{north}", "--log-level", "ERROR", *world],
            cwd=ROOT,
        ))
    return procs


class SimClock:
    """Follows the simulation time each vehicle publishes."""

    def __init__(self, session) -> None:
        self.lock = threading.Lock()
        self.first: dict[int, tuple[float, float]] = {}
        self.last: dict[int, tuple[float, float]] = {}
        self.sub = session.declare_subscriber(keys.truth_selector(ARENA), self._on)

    def _on(self, sample) -> None:
        truth = decode(sample.payload.to_bytes(), VehicleTruth)
        now = time.monotonic()
        with self.lock:
            self.last[truth.sysid] = (now, truth.t)

    def mark(self) -> None:
        with self.lock:
            self.first = dict(self.last)

    def rates(self) -> list[float]:
        with self.lock:
            out = []
            for sysid, (w1, t1) in self.last.items():
                if sysid in self.first and w1 > self.first[sysid][0]:
                    w0, t0 = self.first[sysid]
                    out.append((t1 - t0) / (w1 - w0))
            return out


def start_world(speed: float, endpoint: str, folder: Path) -> subprocess.Popen:
    path = folder / "world.json"
    path.write_text(json.dumps({
        "bounds": {"lower": [-20, -20, 0], "upper": [20, 20, 20]},
        "target": {"motion": "static", "position": [0, 0, 8]},
    }))
    return subprocess.Popen(
        [sys.executable, "-m", "world_emulator.process", "--arena", ARENA, "--world-file",
         str(path), "--speed", str(speed), "--zenoh-connect", endpoint, "--log-level", "ERROR"],
        cwd=ROOT,
    )


def measure(count: int, speed: float, window: float, coupled: bool) -> dict:
    router, endpoint = host_router() if coupled else (None, None)
    watcher = open_session(ZenohOptions(connect=(endpoint,))) if coupled else None
    clock = SimClock(watcher) if watcher is not None else None
    folder = Path(tempfile.mkdtemp(prefix="bench-world-"))
    world = [start_world(speed, endpoint, folder)] if endpoint else []
    procs = start(count, speed, endpoint)
    try:
        time.sleep(6.0)  # start-up: imports, zenoh sessions, the first neighbours
        world0, _ = proc_cpu_rss(world)
        cpu0, _ = zip(*(proc_cpu_rss([p]) for p in procs), strict=True)
        if clock:
            clock.mark()
        t0 = time.monotonic()
        time.sleep(window)
        dt = time.monotonic() - t0
        cpu1, rss = zip(*(proc_cpu_rss([p]) for p in procs), strict=True)
        world1, _ = proc_cpu_rss(world)
        shares = [100.0 * (b - a) / dt for a, b in zip(cpu0, cpu1, strict=True)]
        rates = clock.rates() if clock else []
    finally:
        stop_vehicles(procs + world)
        close_quietly(watcher)
        close_quietly(router)
    return {
        "vehicles": count,
        "world": coupled,
        "cpu_pct_median": round(statistics.median(shares), 2),
        "cpu_pct_max": round(max(shares), 2),
        "cpu_pct_total": round(sum(shares), 1),
        "rss_mb_mean": round(statistics.mean(rss), 1),
        "world_cpu_pct": round(100.0 * (world1 - world0) / dt, 2) if world else None,
        "sim_rate_median": round(statistics.median(rates), 3) if rates else None,
        "sim_rate_min": round(min(rates), 3) if rates else None,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--counts", default="4,10,20")
    ap.add_argument("--window", type=float, default=8.0)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    for count in (int(c) for c in args.counts.split(",")):
        for coupled in (True, False):
            row = measure(count, args.speed, args.window, coupled)
            rows.append(row)
            if not args.json:
                rate = "" if row["sim_rate_median"] is None else (
                    f"  sim rate {row['sim_rate_median']:.3f} (min {row['sim_rate_min']:.3f})"
                    f"  world process {row['world_cpu_pct']:.1f} %")
                print(f"{count:3d} vehicles {'world   ' if coupled else 'no world'}: "
                      f"CPU per vehicle median {row['cpu_pct_median']:5.2f} % "
                      f"(max {row['cpu_pct_max']:5.2f}), total {row['cpu_pct_total']:6.1f} %, "
                      f"RSS {row['rss_mb_mean']:.0f} MB{rate}", flush=True)
    if args.json:
        print(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
