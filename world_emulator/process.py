"""The world process: publishes the target and the obstacles over zenoh.

``python -m world_emulator.process --arena A --world-file world.json --zenoh-connect EP``
(``uav-hunt world`` runs the same ``main``). It

- publishes the target (``hunt/<arena>/target/<id>``) every tick, at 20 Hz simulation time;
- publishes every obstacle (``hunt/<arena>/obstacles/<id>``) every ``--obstacle-period``
  simulation seconds (default 0.5 s), and moving ones every tick;
- answers queries on ``hunt/<arena>/obstacles/*`` with the current obstacles (late joiners);
- holds the liveliness token ``hunt/<arena>/alive/world/0``;
- reads ``hunt/<arena>/truth/vehicle/*`` and relays to each vehicle, every tick, the truth
  of the vehicles near it (``hunt/<arena>/truth/near/<sysid>``, world_emulator.neighbours:
  downwash and contact without N x N traffic); the same truth gives the hunters an evasive
  target flees (truth older than 1 s simulation time is ignored);
- is paced by the speed factor ``--speed K`` (simulation seconds = K x wall seconds);
- runs until SIGTERM or SIGINT, then undeclares everything and closes its session.

Errors a user can cause (bad world file, bad arena name, zenoh unreachable) end with one
message on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import zenoh

from protocol import keys
from protocol.constants import WORLD_RATE_HZ, check_speed_factor
from protocol.gcs_state import decode_move_target
from protocol.payloads import Obstacle, PayloadError, TargetSample, encode
from protocol.zenoh_session import (
    RejectLog,
    ZenohConfigError,
    ZenohOptions,
    ZenohUnavailable,
    add_zenoh_arguments,
    close_quietly,
    open_session,
    undeclare_quietly,
)
from world_emulator.neighbours import NeighbourRelay
from world_emulator.schema import parse_world
from world_emulator.world import StaticTarget, TargetState, WorldDescription, WorldError

log = logging.getLogger("world_emulator.process" if __name__ == "__main__" else __name__)

PROG = "uav-hunt world"
OBSTACLE_PERIOD_S = 0.5
WORLD_ID = "0"


class WorldRunner:
    """The world's zenoh shell: owns no session (the caller does), steps the pure world."""

    def __init__(
        self,
        session: zenoh.Session,
        arena: str,
        world: WorldDescription,
        *,
        speed_factor: float = 1.0,
        rate_hz: float = WORLD_RATE_HZ,
        obstacle_period_s: float = OBSTACLE_PERIOD_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        try:
            check_speed_factor(speed_factor)
        except ValueError as exc:
            raise ValueError(f"speed factor {exc}") from None
        self.arena = keys.validate_arena(arena)
        self.world = world
        self.speed_factor = speed_factor
        self.dt = 1.0 / rate_hz
        self.obstacle_period_s = obstacle_period_s
        self._clock = clock
        self._session = session
        self._lock = threading.Lock()
        self._rejects = RejectLog(log)
        self._obstacles: tuple[Obstacle, ...] = world.obstacles_at(0.0)
        self._target: TargetState = world.target.start()
        self.ticks = 0

        self._target_pub = session.declare_publisher(keys.target_key(arena, world.target_id))
        self._obstacle_pubs = {
            o.id: session.declare_publisher(keys.obstacle_key(arena, o.id)) for o in world.obstacles
        }
        self._queryable = session.declare_queryable(
            keys.obstacles_selector(arena), self._on_query, complete=True
        )
        self.relay = NeighbourRelay(session, arena, speed_factor=speed_factor, clock=clock)
        self._token = session.liveliness().declare_token(keys.alive_key(arena, "world", WORLD_ID))
        self._control_sub = session.declare_subscriber(
            keys.world_control_key(arena, keys.WORLD_CONTROL_MOVE_TARGET), self._on_move_target
        )

    # zenoh threads -------------------------------------------------------------------------

    def _on_query(self, query: zenoh.Query) -> None:
        with self._lock:
            obstacles = self._obstacles
        for obstacle in obstacles:
            try:
                query.reply(keys.obstacle_key(self.arena, obstacle.id), encode(obstacle))
            except zenoh.ZError as exc:  # the querier may have gone
                log.debug("reply to %s failed: %s", query.selector, exc)
                return

    def _on_move_target(self, sample: zenoh.Sample) -> None:
        """An operator moves the static target (console `target X,Y,Z`)."""
        key = str(sample.key_expr)
        try:
            move = decode_move_target(sample.payload.to_bytes())
        except PayloadError as exc:
            self._rejects.reject(key, exc)
            return
        if not isinstance(self.world.target, StaticTarget):
            log.warning("move_target ignored: the target is not static")
            return
        with self._lock:
            self.world = dataclasses.replace(self.world, target=StaticTarget(move.position))
        log.info("target moved to %s by the operator", move.position)

    # the loop ------------------------------------------------------------------------------

    def tick(self, t: float) -> None:
        """Advance the world to simulation time t and publish what changed."""
        fresh = self.relay.tick(t)
        hunters = np.asarray([truth.position for truth in fresh.values()], dtype=float)
        self._target = self.world.target.advance(self._target, t, hunters.reshape(-1, 3))
        state = self._target
        self._target_pub.put(
            encode(TargetSample(t, self.world.target_id, state.position, state.velocity))
        )
        obstacles = self.world.obstacles_at(t)
        with self._lock:
            self._obstacles = obstacles
        period_ticks = max(1, round(self.obstacle_period_s / self.dt))
        everything = self.ticks % period_ticks == 0
        for obstacle in obstacles:
            if everything or obstacle.is_moving:
                self._obstacle_pubs[obstacle.id].put(encode(obstacle))
        self.ticks += 1

    def run(self, stop: threading.Event) -> None:
        """Tick at the rate in simulation time until ``stop`` is set."""
        wall_dt = self.dt / self.speed_factor
        start = self._clock()
        k = 0
        log.info(
            "world running: arena %s, target %s, %d obstacle(s), speed x%g",
            self.arena,
            type(self.world.target).__name__,
            len(self.world.obstacles),
            self.speed_factor,
        )
        while not stop.is_set():
            self.tick(k * self.dt)
            k += 1
            delay = start + k * wall_dt - self._clock()
            if delay < -0.5:  # fell far behind (suspended, overloaded): do not burst
                log.debug("world fell %.2f s behind; resynchronising", -delay)
                start = self._clock() - k * wall_dt
                delay = 0.0
            if delay > 0 and stop.wait(delay):
                break

    def close(self) -> None:
        undeclare_quietly(
            [
                self._control_sub,
                self._token,
                self._queryable,
                self._target_pub,
                *self._obstacle_pubs.values(),
            ]
        )
        self.relay.close()


def load_world_file(path: str | Path) -> WorldDescription:
    """Read a JSON world file (:mod:`world_emulator.schema`); raises WorldError naming the
    file and the key."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise WorldError("cannot read", str(exc.strerror or exc), source=str(path)) from None
    except UnicodeDecodeError:
        raise WorldError("cannot read", "not UTF-8 text", source=str(path)) from None
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise WorldError("not valid JSON", str(exc), source=str(path)) from None
    try:
        return parse_world(data)
    except WorldError as exc:
        raise WorldError(exc.key, exc.problem, source=str(path)) from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG, description="Publish the simulated target and obstacles over zenoh."
    )
    parser.add_argument("--arena", default="default", help="arena name (default: default)")
    parser.add_argument(
        "--speed", type=float, default=1.0, metavar="K", help="speed factor (sim s per wall s)"
    )
    parser.add_argument("--world-file", metavar="FILE", help="JSON world description")
    parser.add_argument(
        "--obstacle-period",
        type=float,
        default=OBSTACLE_PERIOD_S,
        metavar="S",
        help=f"republish every obstacle every S simulation seconds (default {OBSTACLE_PERIOD_S})",
    )
    parser.add_argument("--log-level", default="INFO", help="logging level (default INFO)")
    add_zenoh_arguments(parser)
    return parser


def _fail(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=getattr(logging, str(args.log_level).upper(), logging.INFO),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    try:
        keys.validate_arena(args.arena)
    except keys.InvalidName as exc:
        return _fail(f"--arena: {exc}")
    try:
        check_speed_factor(args.speed)
    except ValueError as exc:
        return _fail(f"--speed: {exc}")
    if not (math.isfinite(args.obstacle_period) and args.obstacle_period > 0):
        return _fail(f"--obstacle-period: must be > 0, got {args.obstacle_period}")
    if args.world_file:
        try:
            world = load_world_file(args.world_file)
        except WorldError as exc:
            return _fail(str(exc))
    else:
        world = WorldDescription(target=StaticTarget((0.0, 0.0, 3.0)))
        log.info("no --world-file: a static target at (0, 0, 3) and no obstacles")

    try:
        session = open_session(ZenohOptions.from_args(args))
    except (ZenohUnavailable, ZenohConfigError) as exc:
        return _fail(str(exc))

    stop = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        log.info("%s: stopping", signal.Signals(signum).name)
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    runner = None
    try:
        runner = WorldRunner(
            session,
            args.arena,
            world,
            speed_factor=args.speed,
            obstacle_period_s=args.obstacle_period,
        )
        runner.run(stop)
    except zenoh.ZError as exc:
        return _fail(f"zenoh: {str(exc).split(' at /')[0]}")
    finally:
        if runner is not None:
            runner.close()
        close_quietly(session)
        for s, handler in previous.items():
            signal.signal(s, handler)
    log.info("world stopped after %d ticks", runner.ticks if runner else 0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
