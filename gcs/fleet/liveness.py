"""Link liveness: lost after a timeout without heartbeat, back as soon as traffic returns.

Timers on the event loop's clock, re-armed on every heartbeat (no polling). The
timeout is given in wall seconds; the fleet passes 3 simulation seconds / K.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable

log = logging.getLogger(__name__)


class LinkWatch:
    """Declares a link lost after a heartbeat timeout and back when traffic returns."""

    def __init__(
        self,
        timeout_wall_s: float,
        on_lost: Callable[[float], None],
        on_back: Callable[[float], None],
    ) -> None:
        self.timeout = timeout_wall_s
        self._on_lost = on_lost
        self._on_back = on_back
        self.last_heartbeat: float | None = None  # loop clock
        self.last_traffic: float | None = None
        self.lost = False
        self._lost_at = 0.0
        self._timer: asyncio.TimerHandle | None = None

    @property
    def connected(self) -> bool:
        return self.last_heartbeat is not None and not self.lost

    def traffic(self, now: float) -> None:
        """Any valid frame from the vehicle."""
        self.last_traffic = now
        if self.lost:
            self.lost = False
            self._arm(now)
            self._on_back(now - self._lost_at)

    def heartbeat(self, now: float) -> None:
        self.last_heartbeat = now
        self.traffic(now)
        self._arm(now)

    def heartbeat_age(self, now: float) -> float | None:
        return None if self.last_heartbeat is None else now - self.last_heartbeat

    def traffic_age(self, now: float) -> float | None:
        return None if self.last_traffic is None else now - self.last_traffic

    def close(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None

    def _arm(self, now: float) -> None:
        if self._timer is not None:
            self._timer.cancel()
        self._timer = asyncio.get_running_loop().call_at(now + self.timeout, self._expire)

    def _expire(self) -> None:
        self._timer = None
        if self.lost or self.last_heartbeat is None:
            return
        self.lost = True
        now = asyncio.get_running_loop().time()
        self._lost_at = now
        self._on_lost(now - self.last_heartbeat)
