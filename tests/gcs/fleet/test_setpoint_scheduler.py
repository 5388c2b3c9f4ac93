"""The setpoint scheduler on a real event loop: when a set-point goes out, and how often.

The sends go to a recorder instead of a socket (the link is not what is under test).
Periods are 0.1 s so that a loaded machine's timer jitter (a few ms) stays far from the
margins asserted.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator

import pytest

from gcs.fleet.frames import LocalFrame
from gcs.fleet.setpoints import PositionTarget, SetpointScheduler, position_target_message

PERIOD = 0.1  # wall s
KEEPALIVE_AFTER_FRESH = 1.5  # periods: the first repeat after a fresh send
FRESH_GAP = 0.25  # periods: fresh sends apart at least
FRAME = LocalFrame(0.0, 0.0, 0.0, "HOME_POSITION")


def message(x: float):
    return position_target_message(PositionTarget((x, 0.0, 5.0)), FRAME, 1, 1)


class Recorder:
    """The stream's send callable: each message's x (ENU east = NED y) and loop time."""

    def __init__(self) -> None:
        self.sent: list[tuple[float, float]] = []
        self.event = asyncio.Event()

    def __call__(self, msg) -> bool:
        self.sent.append((msg.y, asyncio.get_running_loop().time()))
        self.event.set()
        return True

    async def next(self, timeout: float = 1.0) -> tuple[float, float]:
        self.event.clear()
        await asyncio.wait_for(self.event.wait(), timeout)
        return self.sent[-1]


@contextlib.asynccontextmanager
async def running() -> AsyncIterator[SetpointScheduler]:
    scheduler = SetpointScheduler(lambda: 0)
    task = asyncio.create_task(scheduler.run())
    try:
        yield scheduler
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task


async def test_a_new_target_goes_out_at_once_not_at_the_streams_next_slot():
    rec = Recorder()
    async with running() as s:
        s.set(1, message(0.0), PERIOD, rec)
        await rec.next()
        await asyncio.sleep(0.3 * PERIOD)  # mid-period: the next slot is 0.7 periods away
        loop = asyncio.get_running_loop()
        t_set = loop.time()
        s.set(1, message(1.0), PERIOD, rec)
        x, t_sent = await rec.next()
    assert x == 1.0
    assert t_sent - t_set < 0.1 * PERIOD


async def test_set_once_per_period_sends_each_target_once_and_no_copies():
    """A controller ticking at the stream's rate: every tick's set-point goes out once, at
    its tick (the keep-alive waits 1.5 periods, so a tick a little late is not beaten).
    The tick's own computing takes 0-10 ms, as the hunt's does."""
    rec = Recorder()
    loop = asyncio.get_running_loop()
    async with running() as s:
        t0 = loop.time()
        for k in range(20):
            tick_done = t0 + k * PERIOD + 0.005 * (k % 3)
            await asyncio.sleep(max(tick_done - loop.time(), 0.0))
            s.set(1, message(float(k)), PERIOD, rec)
        await asyncio.sleep(0.5 * PERIOD)
    xs = [x for x, _ in rec.sent]
    assert xs == [float(k) for k in range(20)]


async def test_the_keepalive_repeats_the_last_target_after_1_5_periods_then_every_period():
    rec = Recorder()
    async with running() as s:
        s.set(1, message(0.0), PERIOD, rec)
        _, t_first = await rec.next()
        repeats = [await rec.next() for _ in range(4)]
    times = [t_first] + [t for _, t in repeats]
    assert all(x == 0.0 for x, _ in repeats)
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    assert gaps[0] == pytest.approx(KEEPALIVE_AFTER_FRESH * PERIOD, abs=0.02)
    for g in gaps[1:]:
        assert g == pytest.approx(PERIOD, abs=0.02)


async def test_setting_faster_than_the_rate_cannot_flood_the_link_and_the_last_target_wins():
    rec = Recorder()
    loop = asyncio.get_running_loop()
    async with running() as s:
        s.set(1, message(0.0), PERIOD, rec)
        await rec.next()
        t0 = loop.time()
        k = 0
        while loop.time() - t0 < 3 * PERIOD:  # a set-point every millisecond
            k += 1
            s.set(1, message(float(k)), PERIOD, rec)
            await asyncio.sleep(0.001)
        t_last = loop.time()
        await asyncio.sleep(FRESH_GAP * PERIOD + 0.02)
    times = [t for _, t in rec.sent]
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    assert min(gaps) >= FRESH_GAP * PERIOD - 0.002
    assert len(rec.sent) <= 1 + 3 / FRESH_GAP + 1  # not the ~300 sets
    x_last, t_sent = rec.sent[-1]
    assert x_last == float(k)
    assert t_sent - t_last <= FRESH_GAP * PERIOD + 0.01
