"""The GCS's picture of the arena: the latest target(s) and obstacles, with their age.

The picture is what a perception system publishes (in simulation the world process does):
``hunt/<arena>/target/*`` and ``hunt/<arena>/obstacles/*``. At start it also asks the world's
queryable for the current obstacles, so a late joiner has them at once, and it follows the
world's liveliness token (``hunt/<arena>/alive/world/*``), asking again when a world appears
(a world started after the picture).

Age and staleness. A sample's age is ``K x (wall seconds since it was received)``, with K the
speed factor: simulation seconds without any clock synchronisation between processes (the
payload's own ``t`` is the publisher's simulation time, kept for reference). A target older
than ``stale_after_s`` (default 0.5 s simulation time) is stale, and the snapshot says so and
why. Obstacles have their own threshold (default 2 s: static ones are republished at 2 Hz);
a stale obstacle is kept (obstacles do not vanish when their publisher goes quiet), a deleted
one is dropped.

A malformed, foreign or mismatched payload is ignored with a warning (rate-limited per key)
and counted; the picture keeps its last good value.

``PictureState`` is the pure, thread-safe core (fed with keys and bytes); ``Picture`` is its
zenoh shell. Callbacks run on zenoh threads; ``snapshot()`` returns a frozen value.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import zenoh

from protocol import keys
from protocol.payloads import Obstacle, PayloadError, TargetSample, Vec3, decode
from protocol.zenoh_session import RejectLog, undeclare_quietly

log = logging.getLogger(__name__)

DEFAULT_STALE_AFTER_S = 0.5
DEFAULT_OBSTACLE_STALE_AFTER_S = 2.0
DEFAULT_QUERY_TIMEOUT_S = 1.0
JUMP_TOLERANCE_M = 0.5  # beyond the target's possible travel between two samples


@dataclass(frozen=True)
class TargetView:
    """A target sample with its age (simulation seconds) and whether it is stale."""

    sample: TargetSample
    age_s: float
    stale: bool

    @property
    def id(self) -> str:
        return self.sample.id

    @property
    def position(self) -> Vec3:
        return self.sample.position

    @property
    def velocity(self) -> Vec3:
        return self.sample.velocity

    def estimate(self) -> Vec3:
        """The position now, extrapolated from the sample at constant velocity over its age."""
        return self.sample.predict(self.sample.t + self.age_s)


@dataclass(frozen=True)
class ObstacleView:
    """An obstacle with its age (simulation seconds) and whether it is stale."""

    obstacle: Obstacle
    age_s: float
    stale: bool

    @property
    def id(self) -> str:
        return self.obstacle.id

    def estimate(self) -> Obstacle:
        """The obstacle now: a moving one extrapolated over its age."""
        return self.obstacle.at(self.obstacle.t + self.age_s)


@dataclass(frozen=True)
class PictureSnapshot:
    """The picture at one instant. ``targets`` and ``obstacles`` are sorted by id."""

    targets: tuple[TargetView, ...]
    obstacles: tuple[ObstacleView, ...]
    world_alive: bool
    rejected: int
    stale_after_s: float

    def target(self, target_id: str | None = None) -> TargetView | None:
        """The target with that id (None if absent); with no id, the freshest one, so that
        an entry that went silent never hides a live one."""
        if target_id is not None:
            return next((v for v in self.targets if v.id == target_id), None)
        return min(self.targets, key=lambda v: v.age_s, default=None)

    def obstacle(self, obstacle_id: str) -> ObstacleView | None:
        for view in self.obstacles:
            if view.id == obstacle_id:
                return view
        return None

    @property
    def stale_reason(self) -> str | None:
        """Why the picture is stale (no target, or the first target too old); None if fresh."""
        view = self.target()
        if view is None:
            return "no target received"
        if view.stale:
            return (
                f"target {view.id} is {view.age_s:.2f} s old (stale after {self.stale_after_s:g} s)"
            )
        return None

    @property
    def is_stale(self) -> bool:
        return self.stale_reason is not None


@dataclass
class _Entry:
    value: TargetSample | Obstacle
    received: float  # wall clock


class PictureState:
    """The picture's pure core: feed it keys and payload bytes, read snapshots. Thread-safe."""

    def __init__(
        self,
        arena: str,
        *,
        speed_factor: float = 1.0,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
        obstacle_stale_after_s: float = DEFAULT_OBSTACLE_STALE_AFTER_S,
        clock: Callable[[], float] = time.monotonic,
        max_target_speed: float | None = None,
    ) -> None:
        """``max_target_speed`` (m/s, when known): a target sample that jumps farther from
        the last accepted one than the target could travel is dropped, as is one that is
        not newer than it (stale or replayed). A stale entry is replaced by any sample."""
        if not speed_factor > 0:
            raise ValueError(f"speed factor must be > 0, got {speed_factor}")
        if not (stale_after_s > 0 and obstacle_stale_after_s > 0):
            raise ValueError("staleness thresholds must be > 0")
        self.arena = keys.validate_arena(arena)
        self.speed_factor = float(speed_factor)
        self.stale_after_s = float(stale_after_s)
        self.obstacle_stale_after_s = float(obstacle_stale_after_s)
        self._clock = clock
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self._targets: dict[str, _Entry] = {}
        self._obstacles: dict[str, _Entry] = {}
        self._alive_worlds: set[str] = set()
        self._rejects = RejectLog(log)
        self.from_query = 0  # obstacles that came from the initial query
        self.max_target_speed = max_target_speed
        self.implausible = 0  # target samples dropped as stale, replayed or jumping

    @property
    def rejected(self) -> int:
        return self._rejects.count

    def ingest(
        self, key: str, payload: bytes | None, *, deleted: bool = False, from_query: bool = False
    ) -> bool:
        """Take one sample; True if it changed the picture. Never raises for bad input."""
        parsed = keys.parse_key(key)
        if (
            parsed is None
            or parsed.arena != self.arena
            or parsed.kind not in ("target", "obstacles")
        ):
            self._rejects.reject(key, "not a target or obstacle key of this arena")
            return False
        table = self._targets if parsed.kind == "target" else self._obstacles
        if deleted:
            with self._changed:
                removed = table.pop(parsed.ident, None) is not None
                self._changed.notify_all()
            return removed
        data = payload if payload is not None else b""
        value: TargetSample | Obstacle
        try:
            if parsed.kind == "target":
                value = decode(data, TargetSample)
            else:
                value = decode(data, Obstacle)
            if value.id != parsed.ident:
                raise PayloadError(f"id {value.id!r} does not match the key")
        except PayloadError as exc:
            self._rejects.reject(key, exc)
            return False
        with self._changed:
            if from_query and parsed.ident in table:
                return False  # a live sample is at least as recent as the query's answer
            if isinstance(value, TargetSample):
                why = self._implausible(value, table.get(parsed.ident))
                if why is not None:
                    self.implausible += 1
                    self._rejects.reject(key, why)
                    return False
            table[parsed.ident] = _Entry(value, self._clock())
            if from_query:
                self.from_query += 1
            self._changed.notify_all()
        return True

    def _implausible(self, sample: TargetSample, last: _Entry | None) -> str | None:
        """Why a target sample cannot follow the last accepted one; None if it can."""
        if last is None:
            return None
        age = (self._clock() - last.received) * self.speed_factor
        if age > self.stale_after_s:
            return None  # the old entry is dead: it must not block a live one
        prev = last.value
        assert isinstance(prev, TargetSample)
        dt = sample.t - prev.t
        if dt <= 0.0:
            return f"sample time {sample.t:.3f} s is not newer than {prev.t:.3f} s"
        if self.max_target_speed is None:
            return None
        jump = math.dist(sample.position, prev.predict(sample.t))
        allowed = self.max_target_speed * dt + JUMP_TOLERANCE_M
        if jump > allowed:
            return f"jumps {jump:.2f} m in {dt:.2f} s (the target moves at most {allowed:.2f} m)"
        return None

    def forget_target(self, ident: str) -> None:
        """Drop a target entry, so that its next sample is taken whatever it says (after
        the ground station itself moved the simulated target)."""
        with self._changed:
            self._targets.pop(ident, None)
            self._changed.notify_all()

    def set_world_alive(self, ident: str, alive: bool) -> None:
        with self._changed:
            if alive:
                self._alive_worlds.add(ident)
            else:
                self._alive_worlds.discard(ident)
            self._changed.notify_all()

    def _snapshot_locked(self) -> PictureSnapshot:
        now = self._clock()
        k = self.speed_factor

        def age(entry: _Entry) -> float:
            return max(0.0, (now - entry.received) * k)

        targets = tuple(
            TargetView(e.value, age(e), age(e) > self.stale_after_s)  # type: ignore[arg-type]
            for _, e in sorted(self._targets.items())
        )
        obstacles = tuple(
            ObstacleView(e.value, age(e), age(e) > self.obstacle_stale_after_s)  # type: ignore[arg-type]
            for _, e in sorted(self._obstacles.items())
        )
        return PictureSnapshot(
            targets=targets,
            obstacles=obstacles,
            world_alive=bool(self._alive_worlds),
            rejected=self._rejects.count,
            stale_after_s=self.stale_after_s,
        )

    def snapshot(self) -> PictureSnapshot:
        with self._lock:
            return self._snapshot_locked()

    def wait_until(
        self, predicate: Callable[[PictureSnapshot], bool], timeout_s: float
    ) -> PictureSnapshot | None:
        """Block until ``predicate(snapshot)`` holds (re-checked on every change and every
        50 ms for time-based predicates) or ``timeout_s`` wall seconds pass (then None)."""
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while True:
                snap = self._snapshot_locked()
                if predicate(snap):
                    return snap
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._changed.wait(min(remaining, 0.05))


class Picture:
    """The picture kept up to date from zenoh; ``close()`` (or ``with``) when done.

    The session belongs to the caller and stays open.
    """

    def __init__(
        self,
        session: zenoh.Session,
        arena: str,
        *,
        speed_factor: float = 1.0,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
        obstacle_stale_after_s: float = DEFAULT_OBSTACLE_STALE_AFTER_S,
        query_timeout_s: float = DEFAULT_QUERY_TIMEOUT_S,
        clock: Callable[[], float] = time.monotonic,
        max_target_speed: float | None = None,
    ) -> None:
        self.state = PictureState(
            arena,
            speed_factor=speed_factor,
            stale_after_s=stale_after_s,
            obstacle_stale_after_s=obstacle_stale_after_s,
            clock=clock,
            max_target_speed=max_target_speed,
        )
        self.arena = self.state.arena
        self.initial_query_done = threading.Event()
        self._session = session
        self._query_timeout_s = query_timeout_s
        self._entities: list = []
        self._entities.append(
            session.declare_subscriber(keys.target_selector(self.arena), self._on_sample)
        )
        self._entities.append(
            session.declare_subscriber(keys.obstacles_selector(self.arena), self._on_sample)
        )
        self._entities.append(
            session.liveliness().declare_subscriber(
                keys.alive_selector(self.arena, keys.ROLE_WORLD), self._on_alive, history=True
            )
        )
        # late joiner: the world's queryable answers with the current obstacles
        self._query_obstacles(self.initial_query_done.set)

    def _query_obstacles(self, done: Callable[[], object] | None = None) -> None:
        self._session.get(
            keys.obstacles_selector(self.arena),
            zenoh.handlers.Callback(self._on_reply, done),
            timeout=self._query_timeout_s,
        )

    # zenoh threads -------------------------------------------------------------------------

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            deleted = sample.kind == zenoh.SampleKind.DELETE
            payload = None if deleted else sample.payload.to_bytes()
            self.state.ingest(str(sample.key_expr), payload, deleted=deleted)
        except Exception:  # noqa: BLE001 - never let a bad sample kill zenoh's thread
            log.exception("picture: unexpected error handling a sample")

    def _on_reply(self, reply: zenoh.Reply) -> None:
        try:
            sample = reply.ok
            if sample is None:
                log.debug("obstacle query: error reply")
                return
            self.state.ingest(str(sample.key_expr), sample.payload.to_bytes(), from_query=True)
        except Exception:  # noqa: BLE001
            log.exception("picture: unexpected error handling a reply")

    def _on_alive(self, sample: zenoh.Sample) -> None:
        parsed = keys.parse_key(str(sample.key_expr))
        if parsed is None:
            return
        alive = sample.kind == zenoh.SampleKind.PUT
        log.info("world %s %s", parsed.ident, "alive" if alive else "gone")
        self.state.set_world_alive(parsed.ident, alive)
        if alive:  # a world that started after us: ask it for its obstacles now
            try:
                self._query_obstacles()
            except zenoh.ZError as exc:
                log.debug("obstacle query on world liveliness failed: %s", exc)

    # API -----------------------------------------------------------------------------------

    @property
    def rejected(self) -> int:
        return self.state.rejected

    def snapshot(self) -> PictureSnapshot:
        return self.state.snapshot()

    def wait_until(
        self, predicate: Callable[[PictureSnapshot], bool], timeout_s: float
    ) -> PictureSnapshot | None:
        return self.state.wait_until(predicate, timeout_s)

    def close(self) -> None:
        undeclare_quietly(self._entities)
        self._entities.clear()

    def __enter__(self) -> Picture:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
