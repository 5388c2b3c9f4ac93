"""`uav-vehicle`: one emulated PX4-like quadrotor on PX4 SITL's ports."""

from __future__ import annotations

import argparse
import logging
import sys

from protocol.constants import check_speed_factor
from protocol.geodesy import parse_origin
from protocol.mavsign import SigningKeyError, load_key_file
from protocol.px4 import DEFAULT_ORIGIN
from protocol.zenoh_session import ZenohConfigError, ZenohOptions, add_zenoh_arguments

from .params import ParamError, ParamStore
from .process import PortInUse, VehicleConfig, VehicleProcess
from .world_coupling import WorldCoupling
from .world_link import WorldLink

PROG = "uav-vehicle"


def _home(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        east, north = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y in metres (ENU), got {text!r}") from None
    return east, north


def _origin(text: str):
    try:
        return parse_origin(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument(
        "--instance",
        "-i",
        type=int,
        default=0,
        help="instance I: sysid I+1, ports 14580+I (offboard) and 18570+I (GCS)",
    )
    p.add_argument(
        "--home",
        type=_home,
        default=(0.0, 0.0),
        metavar="X,Y",
        help="spawn point in the world ENU frame, metres (default 0,0)",
    )
    p.add_argument(
        "--origin",
        type=_origin,
        default=None,
        metavar="LAT,LON,ALT",
        help=f"shared geodetic origin (default PX4's {','.join(map(str, DEFAULT_ORIGIN))})",
    )
    p.add_argument("--speed", type=float, default=1.0, help="simulation speed factor K")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set a parameter at start (repeatable)",
    )
    p.add_argument("--bind", default="127.0.0.1", help="local address of both links")
    p.add_argument("--remote-host", default="127.0.0.1", help="where the links send first")
    p.add_argument(
        "--signing-key",
        metavar="FILE",
        help="MAVLink 2 signing key (32 raw bytes or 64 hex characters): sign what is sent, "
        "accept only frames signed with it (PX4's rule; default: no signing)",
    )
    p.add_argument(
        "--arena",
        default="default",
        help="zenoh arena: simulation truth under hunt/<arena>/ (downwash, collisions)",
    )
    p.add_argument(
        "--no-world",
        action="store_true",
        help="do not use zenoh at all: no downwash, no collisions",
    )
    add_zenoh_arguments(p)
    p.add_argument(
        "--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"], type=str.upper
    )
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=args.log_level,
        format=f"%(asctime)s vehicle{args.instance} %(levelname)s %(name)s: %(message)s",
    )
    if not 0 <= args.instance <= 249:
        parser.error(f"--instance must be in 0..249, got {args.instance}")
    try:
        check_speed_factor(args.speed)
    except ValueError as exc:
        parser.error(f"--speed {exc}")
    store = ParamStore()
    params: dict[str, float] = {}
    for assignment in args.param:
        try:
            store.set_from_text(assignment)
        except ParamError as e:
            parser.error(f"--param {assignment}: {e}")
        name = assignment.partition("=")[0].strip()
        params[name] = store[name]
    key = None
    if args.signing_key:
        try:
            key = load_key_file(args.signing_key)
        except SigningKeyError as e:
            parser.error(f"--signing-key {e}")
    cfg = VehicleConfig(
        instance=args.instance,
        home_en=args.home,
        speed=args.speed,
        bind_host=args.bind,
        remote_host=args.remote_host,
        params=params,
        signing_key=key,
    )
    if args.origin is not None:
        cfg.origin = args.origin
    try:
        proc = VehicleProcess(cfg)
    except PortInUse as e:
        print(
            f"{PROG}: error: {e} (instance {args.instance}); is another vehicle running?",
            file=sys.stderr,
        )
        return 2
    link = None
    if not args.no_world:
        try:
            link = WorldLink.open(
                ZenohOptions.from_args(args), args.arena, cfg.sysid, speed_factor=cfg.speed
            )
        except (ZenohConfigError, ValueError) as e:
            proc.close()
            print(f"{PROG}: error: {e}", file=sys.stderr)
            return 2
        proc.world_link = WorldCoupling(link, cfg.sysid, cfg.home_en)
    try:
        proc.run()
    finally:
        if link is not None:
            link.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
