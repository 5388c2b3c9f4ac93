"""The world's neighbour relay: each vehicle gets the truth of only the vehicles that can act on it.

Every vehicle publishes its truth at 25 Hz (``hunt/<arena>/truth/vehicle/<sysid>``). Were each
vehicle to read everyone's, the truth traffic would grow as N x N: measured with 20 vehicle
processes at speed 1 (bench/bench_vehicle_world.py), the world coupling then cost each vehicle
more than its own flight model. Instead the world process reads every truth once (N x 25 Hz,
linear) and, every world tick, publishes to each vehicle (``hunt/<arena>/truth/near/<sysid>``,
:func:`protocol.payloads.encode_neighbours`) the truth of the vehicles within its reach:

- above it and inside the downwash cone: vertical gap up to ``REACH_ABOVE_M`` and horizontal
  distance up to ``REACH_XY_M + REACH_XY_GROWTH x gap`` (beyond it, even without the margin,
  the emulator's downwash model gives under 3 mN at three times hover thrust, 0.03 % of the
  vehicle's weight: tests/world_emulator/test_neighbours.py checks it against the model);
- or closer than ``REACH_CONTACT_M`` in 3-D (contact, with the largest vehicle radius).

The reach has a margin of ``MARGIN_M`` for what the vehicles move between two updates (truth up
to 40 ms old, relayed up to one world tick later). An empty list is published too: it tells a
vehicle that the relay is there and that nobody is near. Truth older than
``protocol.constants.TRUTH_TIMEOUT_S`` (1 s simulation time) is dropped.

The samples are not handled in zenoh callbacks: they wait in a ring channel that ``tick()``
drains, keeping each key's newest and decoding it once; the relay forwards the bytes as
published.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import numpy as np
import zenoh

from protocol import keys
from protocol.constants import TRUTH_TIMEOUT_S
from protocol.payloads import PayloadError, VehicleTruth, decode, encode_neighbours
from protocol.zenoh_session import RejectLog, undeclare_quietly

log = logging.getLogger(__name__)

QUEUE = 4096  # samples held between two ticks (64 vehicles x 25 Hz x 2.5 s of wall time)
MARGIN_M = 0.5
REACH_ABOVE_M = 5.0 + MARGIN_M  # the downwash model's max_range_m, plus the margin
REACH_XY_M = 1.5 + MARGIN_M
REACH_XY_GROWTH = 0.3  # m per metre of vertical gap
REACH_CONTACT_M = 1.0 + MARGIN_M  # two vehicles of radius up to 0.5 m


def in_reach(positions: np.ndarray) -> np.ndarray:
    """(N, N) booleans: ``[i, j]`` when vehicle j can act on vehicle i (never i on itself).

    positions: (N, 3) ENU, m.
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    d = p[None, :, :] - p[:, None, :]  # d[i, j] = p[j] - p[i]
    horizontal = np.hypot(d[..., 0], d[..., 1])
    gap = d[..., 2]  # > 0: j above i
    wash = (
        (gap > 0.0)
        & (gap <= REACH_ABOVE_M)
        & (horizontal <= REACH_XY_M + REACH_XY_GROWTH * np.maximum(gap, 0.0))
    )
    contact = np.hypot(horizontal, gap) <= REACH_CONTACT_M
    near = wash | contact
    np.fill_diagonal(near, False)
    return near


class NeighbourRelay:
    """Reads every vehicle's truth, relays to each the truth of those near it. Owns no session."""

    def __init__(
        self,
        session: zenoh.Session,
        arena: str,
        *,
        speed_factor: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.arena = keys.validate_arena(arena)
        self.speed_factor = float(speed_factor)
        self._session = session
        self._clock = clock
        self._rejects = RejectLog(log)
        # sysid -> (wall time received, truth, the bytes as published)
        self._latest: dict[int, tuple[float, VehicleTruth, bytes]] = {}
        self._publishers: dict[int, zenoh.Publisher] = {}
        self.relayed = 0
        self._queue = session.declare_subscriber(
            keys.truth_selector(arena), zenoh.handlers.RingChannel(QUEUE)
        )

    @property
    def rejected(self) -> int:
        return self._rejects.count

    def _drain(self) -> None:
        newest: dict[str, zenoh.Sample] = {}
        while (sample := self._queue.try_recv()) is not None:
            newest[str(sample.key_expr)] = sample
        now = self._clock()
        for key, sample in newest.items():
            parsed = keys.parse_key(key)
            if parsed is None or parsed.kind != "truth/vehicle":
                self._rejects.reject(key, "not a vehicle truth key")
                continue
            if sample.kind == zenoh.SampleKind.DELETE:
                self._latest = {s: v for s, v in self._latest.items() if str(s) != parsed.ident}
                continue
            raw = sample.payload.to_bytes()
            try:
                truth = decode(raw, VehicleTruth)
                if str(truth.sysid) != parsed.ident:
                    raise PayloadError(f"sysid {truth.sysid} does not match the key")
            except PayloadError as exc:
                self._rejects.reject(key, exc)
                continue
            self._latest[truth.sysid] = (now, truth, raw)

    def fresh(self) -> dict[int, VehicleTruth]:
        """The vehicles heard from within the timeout (simulation time), by sysid."""
        horizon = TRUTH_TIMEOUT_S / self.speed_factor
        now = self._clock()
        return {s: truth for s, (wall, truth, _) in self._latest.items() if now - wall <= horizon}

    def tick(self, t: float) -> dict[int, VehicleTruth]:
        """Drain the queue and relay; returns the fresh truth (the world's hunters)."""
        self._drain()
        fresh = self.fresh()
        self._latest = {s: self._latest[s] for s in fresh}
        if not fresh:
            return fresh
        sysids = sorted(fresh)
        near = in_reach(np.asarray([fresh[s].position for s in sysids]))
        for i, sysid in enumerate(sysids):
            raws = [self._latest[sysids[j]][2] for j in np.flatnonzero(near[i])]
            publisher = self._publishers.get(sysid)
            if publisher is None:
                publisher = self._session.declare_publisher(keys.near_key(self.arena, sysid))
                self._publishers[sysid] = publisher
            try:
                publisher.put(encode_neighbours(t, sysid, raws))
            except zenoh.ZError as exc:
                log.debug("relay to vehicle %d failed: %s", sysid, exc)
                continue
            self.relayed += 1
        return fresh

    def close(self) -> None:
        undeclare_quietly([self._queue, *self._publishers.values()])
        self._publishers.clear()
