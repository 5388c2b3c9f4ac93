"""Fleet events (frozen values) and the bus that hands them to subscribers.

Subscribe with ``fleet.events()``: an async iterator over a bounded queue of
everything published after the call; when the queue is full the oldest event
is dropped (and counted) rather than blocking the link. Iteration ends when
the fleet closes.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator
from dataclasses import dataclass

from protocol.mavlink import mavlink
from protocol.px4 import FlightMode

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Connected:
    """First heartbeat from the vehicle."""

    sysid: int


@dataclass(frozen=True)
class LinkLost:
    """No heartbeat for the link timeout (simulation seconds)."""

    sysid: int
    silent_s: float


@dataclass(frozen=True)
class LinkBack:
    """Traffic from a lost vehicle again; outage_s in simulation seconds."""

    sysid: int
    outage_s: float


@dataclass(frozen=True)
class ModeChanged:
    """A vehicle's PX4 flight mode changed (None: unknown)."""

    sysid: int
    old: FlightMode | None
    new: FlightMode | None


@dataclass(frozen=True)
class ArmedChanged:
    """A vehicle was armed or disarmed."""

    sysid: int
    armed: bool


@dataclass(frozen=True)
class LandedStateChanged:
    """A vehicle's MAV_LANDED_STATE changed."""

    sysid: int
    old: int
    new: int


@dataclass(frozen=True)
class StatusText:
    """A STATUSTEXT from the vehicle (also kept, the last N, in VehicleState)."""

    sysid: int
    severity: int
    text: str
    compid: int = 1

    @property
    def severity_name(self) -> str:
        entry = mavlink.enums["MAV_SEVERITY"].get(self.severity)
        return entry.name.removeprefix("MAV_SEVERITY_") if entry else str(self.severity)


FleetEvent = (
    Connected | LinkLost | LinkBack | ModeChanged | ArmedChanged | LandedStateChanged | StatusText
)

_CLOSED = object()


class EventSubscription:
    """One subscriber's queue; an async iterator of FleetEvent."""

    def __init__(self, bus: EventBus, maxsize: int) -> None:
        self._bus = bus
        self._queue: asyncio.Queue = asyncio.Queue(maxsize)
        self.dropped = 0
        self._closed = False

    def _put(self, item: object) -> None:
        if self._queue.full():
            self._queue.get_nowait()
            self.dropped += 1
            if self.dropped == 1:
                log.warning("event subscriber too slow: dropping oldest events")
        self._queue.put_nowait(item)

    async def get(self) -> FleetEvent:
        """The next event; raises StopAsyncIteration once the fleet is closed."""
        if self._closed:
            raise StopAsyncIteration
        item = await self._queue.get()
        if item is _CLOSED:
            self._closed = True
            raise StopAsyncIteration
        return item

    def get_nowait(self) -> FleetEvent | None:
        """The next queued event, or None."""
        while not self._closed and not self._queue.empty():
            item = self._queue.get_nowait()
            if item is _CLOSED:
                self._closed = True
                return None
            return item
        return None

    def close(self) -> None:
        self._bus.unsubscribe(self)
        self._closed = True

    def __aiter__(self) -> AsyncIterator[FleetEvent]:
        return self

    async def __anext__(self) -> FleetEvent:
        return await self.get()


class EventBus:
    """Hands every published fleet event to each subscription's queue."""

    def __init__(self) -> None:
        self._subscribers: list[EventSubscription] = []

    def subscribe(self, maxsize: int = 1000) -> EventSubscription:
        sub = EventSubscription(self, maxsize)
        self._subscribers.append(sub)
        return sub

    def unsubscribe(self, sub: EventSubscription) -> None:
        if sub in self._subscribers:
            self._subscribers.remove(sub)

    def publish(self, event: FleetEvent) -> None:
        for sub in self._subscribers:
            sub._put(event)

    def close(self) -> None:
        for sub in self._subscribers:
            sub._put(_CLOSED)
        self._subscribers.clear()
