"""A vehicle's link to the simulated world over zenoh (simulation truth, never the GCS's).

The vehicle loop calls ``publish(truth)`` at 25 Hz (``hunt/<arena>/truth/vehicle/<sysid>``)
and reads ``snapshot()``: the truth of the vehicles near it, as the world process relays it
(``hunt/<arena>/truth/near/<sysid>``, world_emulator.neighbours: only those that can act on
this one by downwash or contact, so the traffic a vehicle reads does not grow with the swarm;
a relay older than ``neighbour_timeout_s`` = 1 s simulation time is dropped), and the obstacles
(``hunt/<arena>/obstacles/*``, fetched from the world's queryable at start, then followed).
It holds the liveliness token ``hunt/<arena>/alive/vehicle/<sysid>``.

Age is ``K x wall seconds since received`` (K the speed factor): no clock sync needed.

The relay is not handled in a zenoh callback: it waits in a small ring channel that
``snapshot()`` drains on the vehicle's own thread, decoding only the newest (no zenoh thread
competes with the 250 Hz loop for the GIL).

Without zenoh (``session=None``, or ``WorldLink.open`` failing to reach the router) the link
is inert: it says so once in the log, ``publish`` does nothing, ``snapshot`` is empty with
``available=False``, and the vehicle flies on without downwash and collisions.
"""

from __future__ import annotations

import argparse
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import zenoh

from protocol import keys
from protocol.constants import TRUTH_TIMEOUT_S
from protocol.payloads import (
    Obstacle,
    PayloadError,
    VehicleTruth,
    decode,
    decode_neighbours,
    encode,
)
from protocol.zenoh_session import (
    RejectLog,
    ZenohConfigError,
    ZenohOptions,
    ZenohUnavailable,
    close_quietly,
    open_session,
    undeclare_quietly,
)

log = logging.getLogger(__name__)

QUERY_TIMEOUT_S = 1.0
NEAR_QUEUE = 8  # relays held between two drains (the newest is the one used)


@dataclass(frozen=True)
class WorldView:
    """What a vehicle knows of the world at one instant: the neighbours near it (sorted by
    sysid) and the obstacles."""

    available: bool
    neighbours: tuple[VehicleTruth, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()

    def neighbour_positions(self) -> np.ndarray:
        """(N, 3) ENU positions of the neighbours."""
        return np.asarray([n.position for n in self.neighbours], dtype=float).reshape(-1, 3)

    def neighbour_thrusts(self) -> np.ndarray:
        """(N,) total thrust (N) of the neighbours (0 when disarmed or crashed)."""
        return np.asarray(
            [n.thrust_n if n.armed and not n.crashed else 0.0 for n in self.neighbours],
            dtype=float,
        )

    def neighbour_radii(self) -> dict[int, float]:
        return {n.sysid: n.radius_m for n in self.neighbours}


class WorldLink:
    """The vehicle's zenoh shell. Thread-safe; ``close()`` when done."""

    def __init__(
        self,
        session: zenoh.Session | None,
        arena: str,
        sysid: int,
        *,
        speed_factor: float = 1.0,
        neighbour_timeout_s: float = TRUTH_TIMEOUT_S,
        clock: Callable[[], float] = time.monotonic,
        owns_session: bool = False,
        unavailable_reason: str = "no zenoh session",
    ) -> None:
        if not speed_factor > 0:
            raise ValueError(f"speed factor must be > 0, got {speed_factor}")
        self.arena = keys.validate_arena(arena)
        self._own_key = keys.truth_key(arena, sysid)
        self._near_key = keys.near_key(arena, sysid)
        self.sysid = sysid
        self.speed_factor = float(speed_factor)
        self.neighbour_timeout_s = float(neighbour_timeout_s)
        self._clock = clock
        self._session = session
        self._owns_session = owns_session
        self._lock = threading.Lock()
        self._near: tuple[float, tuple[VehicleTruth, ...]] | None = None  # (received, truths)
        self._obstacles: dict[str, Obstacle] = {}
        self._rejects = RejectLog(log)
        self._publish_failed = False
        self._entities: list = []
        self._publisher = None
        self._near_queue: zenoh.Subscriber | None = None
        self.initial_query_done = threading.Event()
        if session is None:
            log.warning(
                "vehicle %d: zenoh unavailable (%s): flying without downwash and collisions",
                sysid,
                unavailable_reason,
            )
            self.initial_query_done.set()
            return
        self._publisher = session.declare_publisher(self._own_key)
        self._entities.append(self._publisher)
        self._near_queue = session.declare_subscriber(
            self._near_key, zenoh.handlers.RingChannel(NEAR_QUEUE)
        )
        self._entities.append(self._near_queue)
        self._entities.append(
            session.declare_subscriber(keys.obstacles_selector(arena), self._on_obstacle)
        )
        self._entities.append(
            session.liveliness().declare_token(keys.alive_key(arena, keys.ROLE_VEHICLE, sysid))
        )
        session.get(
            keys.obstacles_selector(arena),
            zenoh.handlers.Callback(self._on_reply, self.initial_query_done.set),
            timeout=QUERY_TIMEOUT_S,
        )

    @classmethod
    def open(
        cls,
        options: ZenohOptions | argparse.Namespace | None,
        arena: str,
        sysid: int,
        **kwargs: object,
    ) -> WorldLink:
        """Open a session from the zenoh options and link through it; inert if that fails.

        A bad config file (ZenohConfigError) is the user's error and is raised.
        """
        try:
            session = open_session(options)
        except ZenohUnavailable as exc:
            return cls(None, arena, sysid, unavailable_reason=str(exc), **kwargs)  # type: ignore[arg-type]
        except ZenohConfigError:
            raise
        return cls(session, arena, sysid, owns_session=True, **kwargs)  # type: ignore[arg-type]

    @property
    def available(self) -> bool:
        return self._session is not None

    @property
    def rejected(self) -> int:
        return self._rejects.count

    # zenoh threads (obstacles) and the drained truth queue ------------------------------------

    def _drain_near(self) -> None:
        """Take the newest queued relay of the neighbours, if any."""
        queue = self._near_queue
        if queue is None:
            return
        newest = None
        try:
            while (sample := queue.try_recv()) is not None:
                newest = sample
        except zenoh.ZError:  # the subscriber was undeclared (closing)
            return
        if newest is None:
            return
        if newest.kind == zenoh.SampleKind.DELETE:
            with self._lock:
                self._near = None
            return
        try:
            _, truths = decode_neighbours(newest.payload.to_bytes(), self.sysid)
        except PayloadError as exc:
            self._rejects.reject(self._near_key, exc)
            return
        with self._lock:
            self._near = (self._clock(), truths)

    def _take_obstacle(self, key: str, payload: bytes | None, *, from_query: bool) -> None:
        parsed = keys.parse_key(key)
        if parsed is None or parsed.kind != "obstacles" or parsed.arena != self.arena:
            self._rejects.reject(key, "not an obstacle key of this arena")
            return
        if payload is None:
            with self._lock:
                self._obstacles.pop(parsed.ident, None)
            return
        try:
            obstacle = decode(payload, Obstacle)
            if obstacle.id != parsed.ident:
                raise PayloadError(f"id {obstacle.id!r} does not match the key")
        except PayloadError as exc:
            self._rejects.reject(key, exc)
            return
        with self._lock:
            if from_query and parsed.ident in self._obstacles:
                return
            self._obstacles[parsed.ident] = obstacle

    def _on_obstacle(self, sample: zenoh.Sample) -> None:
        try:
            deleted = sample.kind == zenoh.SampleKind.DELETE
            payload = None if deleted else sample.payload.to_bytes()
            self._take_obstacle(str(sample.key_expr), payload, from_query=False)
        except Exception:  # noqa: BLE001
            log.exception("world link: unexpected error handling an obstacle")

    def _on_reply(self, reply: zenoh.Reply) -> None:
        try:
            sample = reply.ok
            if sample is not None:
                self._take_obstacle(
                    str(sample.key_expr), sample.payload.to_bytes(), from_query=True
                )
        except Exception:  # noqa: BLE001
            log.exception("world link: unexpected error handling a reply")

    # the vehicle loop ----------------------------------------------------------------------

    def publish(self, truth: VehicleTruth) -> None:
        """Publish this vehicle's truth (no-op when inert; zenoh errors logged once)."""
        if truth.sysid != self.sysid:
            raise ValueError(f"truth of sysid {truth.sysid} published by vehicle {self.sysid}")
        if self._publisher is None:
            return
        try:
            self._publisher.put(encode(truth))
        except zenoh.ZError as exc:
            if not self._publish_failed:
                log.warning("vehicle %d: publishing truth failed: %s", self.sysid, exc)
                self._publish_failed = True

    def snapshot(self) -> WorldView:
        """The fresh neighbours and the current obstacles."""
        if self._session is None:
            return WorldView(available=False)
        self._drain_near()
        now = self._clock()
        horizon = self.neighbour_timeout_s / self.speed_factor
        with self._lock:
            near = self._near
            fresh: tuple[VehicleTruth, ...] = ()
            if near is not None and now - near[0] <= horizon:
                fresh = tuple(sorted(near[1], key=lambda n: n.sysid))
            obstacles = tuple(o for _, o in sorted(self._obstacles.items()))
        return WorldView(available=True, neighbours=fresh, obstacles=obstacles)

    def close(self) -> None:
        undeclare_quietly(self._entities)
        self._entities.clear()
        self._publisher = None
        self._near_queue = None
        if self._owns_session:
            close_quietly(self._session)

    def __enter__(self) -> WorldLink:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
