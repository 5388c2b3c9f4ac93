"""Offboard setpoints: world-ENU targets, their MAVLink messages, and the one sender task.

Targets are given in the world ENU frame and converted to the vehicle's local
NED (through :mod:`frames`) when set. One scheduler task sends every
vehicle's latest setpoint at its fixed rate, on absolute deadlines of the
event loop's clock (no drift, low jitter; a missed slot is skipped, never
burst). Rates are simulation Hz: the wall period is 1 / (rate x K).

A new target replaces the old one and goes out at once, not at the stream's
next slot: a controller ticking at the stream's rate would otherwise have
each set-point wait for a slot it just missed (measured in SITL at speed 4:
a median 0.021 s of simulation time, most of a GCS tick). The repeats are
keep-alives: the first comes 1.5 periods after a fresh send (so that a
controller's next tick, a little late, is not beaten by a copy of the old
one), then one per period. Fresh sends are at least a quarter period apart,
so a caller that sets faster than the rate cannot flood the link.
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from protocol.mavlink import MAVLinkMessage, mavlink

from . import frames
from .frames import LocalFrame, Quaternion, Vec3

log = logging.getLogger(__name__)
M = mavlink

# SET_POSITION_TARGET_LOCAL_NED.type_mask: a set bit means "ignore this field".
IGNORE_POSITION = (
    M.POSITION_TARGET_TYPEMASK_X_IGNORE
    | M.POSITION_TARGET_TYPEMASK_Y_IGNORE
    | M.POSITION_TARGET_TYPEMASK_Z_IGNORE
)
IGNORE_VELOCITY = (
    M.POSITION_TARGET_TYPEMASK_VX_IGNORE
    | M.POSITION_TARGET_TYPEMASK_VY_IGNORE
    | M.POSITION_TARGET_TYPEMASK_VZ_IGNORE
)
IGNORE_ACCELERATION = (
    M.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | M.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | M.POSITION_TARGET_TYPEMASK_AZ_IGNORE
)
IGNORE_YAW = M.POSITION_TARGET_TYPEMASK_YAW_IGNORE
IGNORE_YAW_RATE = M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
# SET_ATTITUDE_TARGET.type_mask: ignore the body rates, use attitude + thrust.
ATTITUDE_TYPE_MASK = (
    M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
    | M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
    | M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
)
SEND_TIMES_KEPT = 20000
EARLY_S = 50e-6  # a timer may fire a hair before its deadline: send anyway
KEEPALIVE_AFTER_FRESH = 1.5  # periods from a fresh send to the first repeat
FRESH_GAP = 0.25  # periods two fresh sends are apart at least


@dataclass(frozen=True)
class PositionTarget:
    """A trajectory setpoint in the world ENU frame; None fields are not sent."""

    position: Vec3 | None
    velocity: Vec3 | None = None
    acceleration: Vec3 | None = None
    yaw: float | None = None  # ENU heading, rad

    def __post_init__(self) -> None:
        if self.position is None and self.velocity is None and self.acceleration is None:
            raise ValueError("a position target needs a position, velocity or acceleration")
        for name in ("position", "velocity", "acceleration"):
            v = getattr(self, name)
            if v is not None and (len(v) != 3 or not all(math.isfinite(c) for c in v)):
                raise ValueError(f"{name} must be 3 finite numbers, got {v!r}")
        if self.yaw is not None and not math.isfinite(self.yaw):
            raise ValueError(f"yaw must be finite, got {self.yaw}")

    @property
    def type_mask(self) -> int:
        mask = IGNORE_YAW_RATE
        if self.position is None:
            mask |= IGNORE_POSITION
        if self.velocity is None:
            mask |= IGNORE_VELOCITY
        if self.acceleration is None:
            mask |= IGNORE_ACCELERATION
        if self.yaw is None:
            mask |= IGNORE_YAW
        return mask


@dataclass(frozen=True)
class AttitudeTarget:
    """Attitude (body FRD in NED, w x y z) and collective thrust 0..1."""

    q_ned: Quaternion
    thrust: float

    def __post_init__(self) -> None:
        if len(self.q_ned) != 4 or not all(math.isfinite(c) for c in self.q_ned):
            raise ValueError(f"q_ned must be 4 finite numbers, got {self.q_ned!r}")
        norm = math.sqrt(sum(c * c for c in self.q_ned))
        if abs(norm - 1.0) > 0.01:
            raise ValueError(f"q_ned must be a unit quaternion (norm {norm:.4f})")
        if not (math.isfinite(self.thrust) and 0.0 <= self.thrust <= 1.0):
            raise ValueError(f"thrust must be in [0, 1], got {self.thrust}")


def position_target_message(
    target: PositionTarget, frame: LocalFrame, sysid: int, compid: int
) -> MAVLinkMessage:
    """SET_POSITION_TARGET_LOCAL_NED (MAV_FRAME_LOCAL_NED) for a world-ENU target."""
    zero = (0.0, 0.0, 0.0)
    pos = frame.position_to_local(target.position) if target.position is not None else zero
    vel = frames.vector_to_local(target.velocity) if target.velocity is not None else zero
    acc = frames.vector_to_local(target.acceleration) if target.acceleration is not None else zero
    yaw = frames.yaw_to_local(target.yaw) if target.yaw is not None else 0.0
    return M.MAVLink_set_position_target_local_ned_message(
        0, sysid, compid, M.MAV_FRAME_LOCAL_NED, target.type_mask, *pos, *vel, *acc, yaw, 0.0
    )


def attitude_target_message(
    target: AttitudeTarget, sysid: int, compid: int
) -> MAVLinkMessage:
    return M.MAVLink_set_attitude_target_message(
        0, sysid, compid, ATTITUDE_TYPE_MASK, list(target.q_ned), 0.0, 0.0, 0.0, target.thrust
    )


@dataclass
class _Stream:
    send: Callable[[MAVLinkMessage], bool]
    message: MAVLinkMessage
    period: float  # wall s
    next_due: float
    started: float
    sent: int = 0
    skipped: int = 0
    last_sent: float = -math.inf
    fresh: bool = True  # the message has not been sent yet


class SetpointScheduler:
    """One task sending every vehicle's setpoint stream; keyed by sysid."""

    def __init__(self, boot_ms: Callable[[], int]) -> None:
        self._boot_ms = boot_ms
        self._streams: dict[int, _Stream] = {}
        self._wake: asyncio.Future[None] | None = None
        self.send_times: dict[int, deque[float]] = {}

    def set(
        self,
        key: int,
        message: MAVLinkMessage,
        period: float,
        send: Callable[[MAVLinkMessage], bool],
    ) -> None:
        """Stream ``message`` every ``period`` wall seconds (replacing what ``key`` sent)."""
        s = self._streams.get(key)
        now = asyncio.get_running_loop().time()
        if s is not None and s.period == period and type(s.message) is type(message):
            # Same stream, new target: out now (or as soon as the fresh-send gap allows).
            s.message, s.fresh = message, True
            s.next_due = max(now, s.last_sent + FRESH_GAP * period)
            self._kick()
            return
        self._streams[key] = _Stream(send, message, period, now, now)
        self.send_times.setdefault(key, deque(maxlen=SEND_TIMES_KEPT))
        self._kick()

    def stop(self, key: int) -> None:
        if self._streams.pop(key, None) is not None:
            self._kick()

    def active(self, key: int) -> bool:
        return key in self._streams

    def started(self, key: int) -> float | None:
        """Wall time (loop clock) the current stream of ``key`` began."""
        s = self._streams.get(key)
        return s.started if s is not None else None

    def message(self, key: int) -> MAVLinkMessage | None:
        s = self._streams.get(key)
        return s.message if s is not None else None

    def _kick(self) -> None:
        if self._wake is not None and not self._wake.done():
            self._wake.set_result(None)

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            now = loop.time()
            if self._streams:
                self._send_due(now)
                due = min(s.next_due for s in self._streams.values())
            else:
                due = math.inf
            self._wake = loop.create_future()
            timer = loop.call_at(due, _wake_up, self._wake) if math.isfinite(due) else None
            try:
                await self._wake
            finally:
                if timer is not None:
                    timer.cancel()

    def _send_due(self, now: float) -> None:
        boot_ms = None
        for key, s in self._streams.items():
            if s.next_due > now + EARLY_S:
                continue
            if boot_ms is None:
                boot_ms = self._boot_ms()
            s.message.time_boot_ms = boot_ms
            s.send(s.message)
            s.sent += 1
            self.send_times[key].append(now)
            s.last_sent = now
            if s.fresh:
                s.fresh = False
                s.next_due = now + KEEPALIVE_AFTER_FRESH * s.period
                continue
            s.next_due += s.period
            if s.next_due <= now:  # fell behind by a whole period: skip, do not burst
                missed = math.floor((now - s.next_due) / s.period) + 1
                s.skipped += missed
                s.next_due += missed * s.period
                log.debug("setpoint stream %d: skipped %d slot(s)", key, missed)


def _wake_up(fut: asyncio.Future[None]) -> None:
    if not fut.done():
        fut.set_result(None)
