"""A STAND-IN for N vehicle processes: one process hosting N emulated vehicles.

    python bench/fleet_standin.py --first-instance 20 --count 64 [--bind 127.0.1.1]

Each vehicle is the emulator's own ``VehicleProcess`` (model, commander, telemetry, both
MAVLink links on PX4 SITL's ports, bound to ``--bind``), but all of them are stepped by
one loop in one process, and a single select() serves all their sockets. It exists for
``bench_fleet.py --standin``: the question there is what the ground station can hold,
and 64 real vehicle processes at speed 1 need more CPU than a 2-core machine has (one
costs ~3 % of a core at rest, see bench_fleet). The GCS cannot tell the difference: the
same frames on the same ports. When the loop cannot keep up the simulation slips (it
runs slower than ``--speed``; the vehicles' telemetry timestamps show it, bench_fleet
reports it as ``veh K``).
"""

from __future__ import annotations

import argparse
import select
import signal
import socket
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vehicle_emulator.dynamics import STEP_S  # noqa: E402
from vehicle_emulator.process import VehicleConfig, VehicleProcess  # noqa: E402

MAX_LAG_S = 0.25  # wall: further behind than this, slip the schedule instead of bursting


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--first-instance", type=int, default=20)
    ap.add_argument("--count", type=int, default=64)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--bind", default="127.0.1.1", help="local address of every vehicle link")
    ap.add_argument("--remote-host", default="127.0.0.1", help="where the links send first")
    args = ap.parse_args(argv)
    vehicles = [
        VehicleProcess(VehicleConfig(
            instance=args.first_instance + i,
            home_en=(3.0 * (i % 8), 3.0 * (i // 8)),
            speed=args.speed,
            bind_host=args.bind,
            remote_host=args.remote_host,
        ))
        for i in range(args.count)
    ]
    owner: dict[socket.socket, tuple[VehicleProcess, object]] = {}
    for v in vehicles:
        for link in v.links:
            owner[link.sock] = (v, link)
    socks = list(owner)
    stop = False

    def on_signal(*_args: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    k = args.speed
    clock = vehicles[0].vehicle
    wall0, sim0 = time.monotonic(), clock.now
    slips = 0

    def receive(timeout: float) -> None:
        try:
            ready, _, _ = select.select(socks, [], [], timeout)
        except InterruptedError:
            return
        for sock in ready:
            proc, link = owner[sock]
            for _ in range(256):
                try:
                    data, addr = sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    continue
                for msg in link.parse(data, addr):  # type: ignore[attr-defined]
                    proc.handler.handle(link, msg, addr)
            link.summarize()  # type: ignore[attr-defined]

    try:
        while not stop:
            due = sim0 + (time.monotonic() - wall0) * k
            behind = (due - clock.now) / k
            if behind > MAX_LAG_S:
                slips += 1
                wall0 += behind - STEP_S / k
                due = sim0 + (time.monotonic() - wall0) * k
            while clock.now + STEP_S * 0.5 <= due and not stop:
                for v in vehicles:
                    v._step()
                receive(0.0)
            receive(max((clock.now + STEP_S - due) / k, 0.0))
    finally:
        for v in vehicles:
            v.close()
    print(f"stand-in: {args.count} vehicles stopped at t={clock.now:.1f} s, {slips} slips",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
