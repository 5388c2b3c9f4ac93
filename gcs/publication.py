"""The ground station's state on zenoh, for watchers (``uav-hunt console --attach``).

:class:`StatePublisher` puts the payloads of :mod:`protocol.gcs_state` on
``hunt/<arena>/gcs/{status,vehicles,plan,events}`` and holds the liveliness token
``hunt/<arena>/alive/gcs/<id>`` while it is open, so a watcher knows when a ground station is
there and when it has gone. It bounds what it sends: status and vehicles at most
``status_hz`` (wall clock; :meth:`StatePublisher.due` tells a caller whether building them is
worth it), the plan when it changed (at most as often) and again every ``plan_refresh_s``,
events as they come. A queryable on ``hunt/<arena>/gcs/*`` answers late joiners with the
latest status, vehicles and plan and the recent events.

It knows zenoh and protocol only; what goes into the payloads is the caller's business.
Thread-safe: the console may say things from another thread than the one that publishes
its view.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import replace

import zenoh

from protocol import keys
from protocol.gcs_state import (
    MAX_EVENTS,
    FleetStatus,
    GcsEvent,
    GcsEvents,
    GcsPlan,
    GcsStatus,
    encode_gcs,
)
from protocol.payloads import PayloadError
from protocol.zenoh_session import undeclare_quietly

log = logging.getLogger(__name__)

STATUS_HZ = 5.0
PLAN_REFRESH_S = 2.0
HISTORY = MAX_EVENTS  # events a late joiner gets

EventLine = tuple[float, str, str]  # (simulation t, text, level: protocol.gcs_state.EVENT_LEVELS)


class StatePublisher:
    """Publishes one ground station's state under ``hunt/<arena>/gcs/...``; ``close()`` it."""

    def __init__(
        self,
        session: zenoh.Session,
        arena: str,
        ident: str | int | None = None,
        *,
        status_hz: float = STATUS_HZ,
        plan_refresh_s: float = PLAN_REFRESH_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.arena = keys.validate_arena(arena)
        self.ident = str(ident if ident is not None else os.getpid())
        self.period_s = 1.0 / status_hz
        self.plan_refresh_s = plan_refresh_s
        self._clock = clock
        self._lock = threading.Lock()
        self._last_status = -float("inf")
        self._last_plan_put = -float("inf")
        self._plan_bytes: bytes | None = None
        self._latest: dict[str, bytes] = {}
        self._history: deque[GcsEvent] = deque(maxlen=HISTORY)
        self._seq = 0
        self.counts = dict.fromkeys(keys.GCS_PARTS, 0)  # puts per part (tests, benchmarks)
        self.closed = False
        self.phase: str | None = None  # of the last status sent
        self.t = 0.0  # simulation time of the last status sent
        # Status, vehicles and plan are state (the next one replaces a dropped one): zenoh
        # may drop them under congestion. Events are a log: a lost line is lost for good,
        # so their publisher blocks instead (they come at a few per second).
        self._pubs = {
            part: session.declare_publisher(
                keys.gcs_key(arena, part),
                congestion_control=(
                    zenoh.CongestionControl.BLOCK
                    if part == keys.GCS_EVENTS
                    else zenoh.CongestionControl.DROP
                ),
            )
            for part in keys.GCS_PARTS
        }
        self._queryable = session.declare_queryable(keys.gcs_selector(arena), self._on_query)
        self._token = session.liveliness().declare_token(keys.gcs_alive_key(arena, self.ident))
        log.info("publishing the GCS state on %s (token %s)", keys.gcs_selector(arena),
                 keys.gcs_alive_key(arena, self.ident))

    # ---- publishing -------------------------------------------------------------------------
    def due(self) -> bool:
        """Status and vehicles would go out now (build them only then)."""
        return not self.closed and self._clock() - self._last_status >= self.period_s

    def publish(
        self,
        status: GcsStatus | None = None,
        vehicles: FleetStatus | None = None,
        plan: GcsPlan | None = None,
        events: Iterable[EventLine] = (),
        *,
        force: bool = False,
    ) -> None:
        """Send what is given and due: ``status``/``vehicles`` at most ``status_hz`` (at once
        with ``force`` or when the phase changed), ``plan`` when it changed or is due for a refresh,
        every event at once. Never raises for a payload that cannot be sent (logged)."""
        with self._lock:
            if self.closed:
                return
            now = self._clock()
            if events:
                self._events(events)
            if status is not None and status.phase != self.phase:
                force = True  # a phase change goes out at once
            if (status is not None or vehicles is not None) and (
                force or now - self._last_status >= self.period_s
            ):
                self._last_status = now
                if status is not None:
                    self.phase, self.t = status.phase, status.t
                    self._put(keys.GCS_STATUS, status)
                if vehicles is not None:
                    self._put(keys.GCS_VEHICLES, vehicles)
            if plan is not None:
                data = _encode_plan(plan)
                if data is not None and (
                    (data != self._plan_bytes and now - self._last_plan_put >= self.period_s)
                    or now - self._last_plan_put >= self.plan_refresh_s
                ):
                    self._plan_bytes, self._last_plan_put = data, now
                    self._send(keys.GCS_PLAN, data)

    def event(self, t: float, text: str, level: str = "info") -> None:
        """One event-log line, sent now."""
        self.publish(events=[(t, text, level)])

    def _events(self, lines: Iterable[EventLine]) -> None:
        batch = []
        for t, text, level in lines:
            try:
                batch.append(GcsEvent(self._seq, max(float(t), 0.0), text[:400], level))
            except (PayloadError, TypeError, ValueError) as e:
                log.debug("event not published: %s", e)
                continue
            self._seq += 1
        if batch:
            self._history.extend(batch)
            for i in range(0, len(batch), MAX_EVENTS):
                self._put(keys.GCS_EVENTS, GcsEvents(tuple(batch[i:i + MAX_EVENTS])))

    def _put(self, part: str, value: GcsStatus | FleetStatus | GcsEvents) -> None:
        try:
            data = encode_gcs(value)
        except PayloadError as e:
            log.warning("GCS %s not published: %s", part, e)
            return
        self._send(part, data)

    def _send(self, part: str, data: bytes) -> None:
        if part != keys.GCS_EVENTS:
            self._latest[part] = data
        try:
            self._pubs[part].put(data)
            self.counts[part] += 1
        except zenoh.ZError as e:  # the session is closing: a watcher misses one update
            log.debug("GCS %s put failed: %s", part, e)

    # ---- late joiners -------------------------------------------------------------------------
    def _on_query(self, query: zenoh.Query) -> None:  # zenoh's thread
        try:
            with self._lock:
                latest = dict(self._latest)
                history = tuple(self._history)
            for part, data in latest.items():
                query.reply(keys.gcs_key(self.arena, part), data)
            if history:
                query.reply(keys.gcs_key(self.arena, keys.GCS_EVENTS),
                            encode_gcs(GcsEvents(history)))
        except Exception:  # noqa: BLE001 - never let a query kill zenoh's thread
            log.debug("GCS state query failed", exc_info=True)

    # ---- closing --------------------------------------------------------------------------------
    def close(self) -> None:
        """Withdraw the token (watchers see the ground station gone) and the publishers."""
        with self._lock:
            if self.closed:
                return
            self.closed = True
        undeclare_quietly([self._token, self._queryable, *self._pubs.values()])


def _encode_plan(plan: GcsPlan) -> bytes | None:
    """The plan's bytes; paths thinned (every other point) until it fits the size limit."""
    for _ in range(8):
        try:
            return encode_gcs(plan)
        except PayloadError as e:
            if not plan.paths or "larger than" not in str(e):
                log.warning("GCS plan not published: %s", e)
                return None
            plan = replace(plan, paths={s: p[::2] if len(p) > 2 else p[:1]
                                        for s, p in plan.paths.items()})
    return None


__all__ = ["EventLine", "StatePublisher"]
