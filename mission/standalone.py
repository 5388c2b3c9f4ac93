"""The simulation halves of a scenario on their own: ``uav-hunt world`` and
``uav-hunt vehicles``.

- ``uav-hunt world SCENARIO [--arena A] [--speed K] [zenoh options]`` publishes the
  scenario's target and obstacles over zenoh, as the launcher's world would, for a
  user flying real PX4 SITL or their own vehicles. Foreground until Ctrl-C.
- ``uav-hunt vehicles SCENARIO [--speed K] [--bind ADDR] [--gcs-host ADDR]
  [--zenoh-listen ENDPOINT] [--zenoh-connect ENDPOINT]`` starts the scenario's vehicle
  processes (homes, parameters) and the zenoh router they share, prints where they are,
  and stays in the foreground until Ctrl-C, so that ``uav-hunt run SCENARIO --external``
  or the console can attach from another terminal or another machine: ``--bind`` is the
  address of the vehicles' MAVLink links, ``--gcs-host`` where they send first (the
  GCS's machine), ``--zenoh-listen`` the router's endpoint (other hosts' routers and
  clients reach it there; default tcp/127.0.0.1 on a free port) and ``--zenoh-connect``
  other routers it links to (docs/multihost.md).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path

from mission.backends.launcher import Launcher, world_dict
from mission.errors import RunFault, UserError
from mission.scenario import Scenario, find_scenario, load_scenario
from protocol.constants import check_speed_factor
from protocol.px4 import GCS_LOCAL_PORT, OFFBOARD_LOCAL_PORT, OFFBOARD_REMOTE_PORT
from protocol.zenoh_session import add_zenoh_arguments

STARTUP_S = 5.0  # wall: a vehicle that exits this early could not start


def _speed(text: str) -> float:
    try:
        return check_speed_factor(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_world_parser(sub: argparse._SubParsersAction) -> None:
    world = sub.add_parser(
        "world", help="publish a scenario's target and obstacles over zenoh (foreground)"
    )
    world.add_argument("scenario", help="a scenario file, or a shipped name (see `scenarios`)")
    world.add_argument("--arena", help="zenoh arena (default: the scenario's)")
    world.add_argument("--speed", type=_speed, help="simulation speed factor K")
    add_zenoh_arguments(world)


def add_vehicles_parser(sub: argparse._SubParsersAction) -> None:
    veh = sub.add_parser(
        "vehicles", help="start a scenario's vehicle processes and their router (foreground)"
    )
    veh.add_argument("scenario", help="a scenario file, or a shipped name (see `scenarios`)")
    veh.add_argument("--arena", help="zenoh arena (default: the scenario's)")
    veh.add_argument("--speed", type=_speed, help="simulation speed factor K")
    veh.add_argument("--out", type=Path, help="folder for the processes' logs")
    veh.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                     help="local address of the vehicles' MAVLink links (default 127.0.0.1)")
    veh.add_argument("--gcs-host", default="127.0.0.1", metavar="ADDR",
                     help="where the vehicles' links send first: the GCS's address (default "
                          "127.0.0.1); each link then answers whoever it last heard from")
    veh.add_argument("--zenoh-listen", action="append", default=[], metavar="ENDPOINT",
                     help="endpoint of the router hosted here, e.g. tcp/10.0.0.5:7447 "
                          "(repeatable; default tcp/127.0.0.1 on a free port)")
    veh.add_argument("--zenoh-connect", action="append", default=[], metavar="ENDPOINT",
                     help="another host's zenoh router to link this one to (repeatable)")


def _scenario(args: argparse.Namespace) -> Scenario:
    scenario = load_scenario(find_scenario(args.scenario))
    return scenario.with_overrides(speed_factor=args.speed)


def run_world(args: argparse.Namespace) -> int:
    """The world process of a scenario, in this process's foreground."""
    from world_emulator import process as world_process

    scenario = _scenario(args)
    arena = args.arena or scenario.arena.name
    with tempfile.TemporaryDirectory(prefix="uav-hunt-world-") as tmp:
        path = Path(tmp) / "world.json"
        path.write_text(json.dumps(world_dict(scenario)))
        argv = [
            "--world-file", str(path),
            "--arena", arena,
            "--speed", str(scenario.speed_factor),
            "--log-level", str(args.log_level).upper(),
        ]
        for endpoint in args.zenoh_connect:
            argv += ["--zenoh-connect", endpoint]
        for endpoint in args.zenoh_listen:
            argv += ["--zenoh-listen", endpoint]
        if args.zenoh_config:
            argv += ["--zenoh-config", str(args.zenoh_config)]
        print(
            f"world of {scenario.name}: arena {arena}, speed {scenario.speed_factor:g}x "
            "(Ctrl-C stops it)",
            file=sys.stderr,
        )
        return world_process.main(argv)


def run_vehicles(args: argparse.Namespace) -> int:
    """A scenario's vehicles and their router, until Ctrl-C (or one of them dies)."""
    scenario = _scenario(args)
    arena = args.arena or scenario.arena.name
    out = args.out or Path("runs") / f"{scenario.name}-vehicles"
    launcher = Launcher(out / "logs", arena, scenario.speed_factor,
                        router_listen=tuple(args.zenoh_listen),
                        router_connect=tuple(args.zenoh_connect))
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        endpoint = launcher.start_router()
        for i, home in enumerate(scenario.vehicles.homes):
            launcher.start_vehicle(i, home, dict(scenario.vehicles.params),
                                   bind=args.bind, remote_host=args.gcs_host)
        n = scenario.vehicles.count
        connects = " ".join(f"--connect udpin://{args.gcs_host}:{OFFBOARD_REMOTE_PORT + i}"
                            for i in range(min(n, 2)))
        print(
            f"{n} vehicles of {scenario.name} (sysid 1..{n}), speed {scenario.speed_factor:g}x, "
            f"arena {arena}\n"
            f"  MAVLink offboard links: UDP {args.bind}:{OFFBOARD_LOCAL_PORT}.."
            f"{OFFBOARD_LOCAL_PORT + n - 1} -> {args.gcs_host}:{OFFBOARD_REMOTE_PORT}.."
            f"{OFFBOARD_REMOTE_PORT + n - 1}\n"
            f"  MAVLink GCS links: UDP {args.bind}:{GCS_LOCAL_PORT}..{GCS_LOCAL_PORT + n - 1}"
            f" -> {args.gcs_host}:14550\n"
            f"  zenoh router: {endpoint}"
            + (f", linked to {', '.join(args.zenoh_connect)}" if args.zenoh_connect else "")
            + f"\n  logs: {out / 'logs'}\n"
            f"attach with: uav-hunt run {args.scenario} --external (this host), or from the "
            f"GCS's host: ... --external --zenoh-connect {endpoint} {connects} ... "
            f"(Ctrl-C stops the vehicles)",
            file=sys.stderr,
        )
        started = time.monotonic()
        while not stop.wait(0.2):
            try:
                launcher.check()
            except UserError as e:
                if time.monotonic() - started < STARTUP_S:
                    raise  # it could not start (a busy port): the user's to fix
                raise RunFault(str(e)) from None  # it died while running
        print("stopping the vehicles", file=sys.stderr)
        return 0
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        launcher.stop()


__all__ = ["add_vehicles_parser", "add_world_parser", "run_vehicles", "run_world"]
