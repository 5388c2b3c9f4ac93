"""Simulation time as the fleet sees it: wall time on the event loop's clock times K.

The vehicles run K times faster than wall time (PX4_SIM_SPEED_FACTOR); so do
the fleet's setpoint rates, heartbeat rate and link-loss threshold. With real
PX4, K = 1. Command acknowledgement timeouts stay in wall time.
"""

from __future__ import annotations

import asyncio
import math


class SimClock:
    """Simulation seconds on the event loop's clock: wall seconds since ``start`` times K."""

    def __init__(self, speed_factor: float = 1.0) -> None:
        if not (math.isfinite(speed_factor) and speed_factor > 0):
            raise ValueError(f"speed_factor must be positive, got {speed_factor}")
        self.speed_factor = float(speed_factor)
        self._t0: float | None = None

    @staticmethod
    def monotonic() -> float:
        """Wall seconds on the running loop's clock (the one call_at schedules on)."""
        return asyncio.get_running_loop().time()

    def start(self) -> None:
        self._t0 = self.monotonic()

    def wall(self, sim_s: float) -> float:
        """Wall seconds that span ``sim_s`` simulation seconds."""
        return sim_s / self.speed_factor

    def sim(self, wall_s: float) -> float:
        return wall_s * self.speed_factor

    def period(self, rate_hz: float) -> float:
        """Wall period of a rate given in simulation Hz."""
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate must be positive, got {rate_hz}")
        return 1.0 / (rate_hz * self.speed_factor)

    def now(self) -> float:
        """Simulation seconds since start()."""
        t0 = self._t0 if self._t0 is not None else self.monotonic()
        return (self.monotonic() - t0) * self.speed_factor
