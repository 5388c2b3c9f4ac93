"""Vehicle emulator benchmark: model step cost and the highest sustained speed factor.

    python bench/bench_vehicle.py [--speeds 10,20,40,60,80] [--window 4]

1. Step cost: microseconds per 250 Hz step of VehicleModel (controllers,
   commander, battery and rigid body), hovering and flying an offboard move;
   median of 7 runs of 2,500 steps.
2. Sustained speed: one `uav-vehicle` process per speed factor K, streaming
   its default telemetry on both links to a listener on 127.0.0.1:14540. The
   achieved factor is simulation time (ATTITUDE.time_boot_ms) over wall time
   across the window; K counts as sustained when achieved >= 0.95 K.
"""

from __future__ import annotations

import argparse
import math
import os
import socket
import statistics
import struct
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from protocol.px4 import MainMode  # noqa: E402
from vehicle_emulator.control import TrajectorySetpoint  # noqa: E402
from vehicle_emulator.dynamics import STEP_S  # noqa: E402
from vehicle_emulator.vehicle import VehicleModel  # noqa: E402

ATTITUDE_ID = 30


def step_cost_us(moving: bool) -> float:
    runs = []
    for _ in range(7):
        v = VehicleModel()
        v.commander.arm(v.state, 0.0)
        v.commander.takeoff(v.state, 0.0, math.nan, 0.0)
        for _ in range(int(6 / STEP_S)):
            v.step()
        sp = TrajectorySetpoint((5.0, 3.0, -4.0), yaw=1.0)
        if moving:
            for _ in range(300):
                v.offboard_setpoint(sp)
                v.step()
            v.commander.set_mode(MainMode.OFFBOARD, 0, v.state, v.now)
        t0 = time.perf_counter()
        for i in range(2500):
            if moving and i % 12 == 0:
                v.offboard_setpoint(sp)
            v.step()
        runs.append((time.perf_counter() - t0) / 2500 * 1e6)
    return statistics.median(runs)


def achieved_speed(k: float, window: float) -> tuple[float, float]:
    """(achieved speed factor, CPU share of the vehicle process) at speed k."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 14540))
    rx.settimeout(0.5)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 14550))  # a listener on the GCS link too, so both links stream
    gcs.setblocking(False)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "vehicle_emulator",
            "--speed",
            str(k),
            "--no-world",
            "--log-level",
            "WARNING",
        ],
        cwd=ROOT,
    )
    try:
        samples: list[tuple[float, float]] = []
        t_end = None
        cpu0 = None
        while True:
            try:
                data = rx.recv(2048)
            except TimeoutError:
                continue
            try:
                while True:
                    gcs.recv(2048)
            except BlockingIOError:
                pass
            if len(data) < 14 or data[0] != 0xFD:
                continue
            msgid = data[7] | (data[8] << 8) | (data[9] << 16)
            if msgid != ATTITUDE_ID:
                continue
            now = time.monotonic()
            # MAVLink 2 trims trailing zero bytes of the payload: pad before decoding.
            payload = data[10 : 10 + data[1]] + bytes(4)
            sim = struct.unpack_from("<I", payload, 0)[0] / 1000.0
            if t_end is None:
                if sim < 1.0:
                    continue  # let it settle into its loop
                t_end = now + window
                cpu0 = _cpu_seconds(proc.pid)
            samples.append((now, sim))
            if now >= t_end:
                break
        cpu = (_cpu_seconds(proc.pid) - cpu0) / (samples[-1][0] - samples[0][0])
        achieved = (samples[-1][1] - samples[0][1]) / (samples[-1][0] - samples[0][0])
        return achieved, cpu
    finally:
        proc.terminate()
        proc.wait(5)
        rx.close()
        gcs.close()


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--speeds", default="10,20,30,40,60")
    ap.add_argument("--window", type=float, default=4.0, help="wall seconds per speed")
    args = ap.parse_args()
    hover = step_cost_us(moving=False)
    move = step_cost_us(moving=True)
    print(
        f"model step (250 Hz, control included): hover {hover:.1f} us, offboard move {move:.1f} us"
    )
    print(f"  => model alone could run {1e6 / (move * 250):.0f}x real time on one core")
    best = 0.0
    print(f"{'K':>6} {'achieved':>9} {'ratio':>6} {'cpu':>5}")
    for k in (float(s) for s in args.speeds.split(",")):
        achieved, cpu = achieved_speed(k, args.window)
        ok = achieved >= 0.95 * k
        best = max(best, k) if ok else best
        verdict = "" if ok else "  not sustained"
        print(f"{k:6.0f} {achieved:9.2f} {achieved / k:6.3f} {cpu:5.2f}{verdict}")
    print(f"highest sustained speed factor with default telemetry: {best:.0f}x")


if __name__ == "__main__":
    main()
