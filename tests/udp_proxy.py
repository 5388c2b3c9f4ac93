"""A UDP loss/jitter proxy for lossy-link tests: it sits where a vehicle sends its
telemetry (PX4 SITL's 14540 + i) and forwards both ways with independent random loss
and delay, as a poor radio link would. Loopback only.

    vehicle (14580+i) --> proxy listens 14540+i --> GCS udpin 127.0.0.1:<gcs_port>
    vehicle          <-- proxy (same socket)   <-- GCS replies to the proxy's address

Delays are drawn per datagram (uniform 0..jitter), so datagrams may be reordered, as
on a real link. Counters say what was dropped.
"""

from __future__ import annotations

import asyncio
import random
from dataclasses import dataclass, field


@dataclass
class LinkStats:
    forwarded: int = 0
    dropped: int = 0


@dataclass
class LossyLink:
    """One vehicle's link through the proxy."""

    listen_port: int  # where the vehicle sends (14540 + i)
    gcs_port: int  # where the GCS listens (udpin)
    loss: float  # probability a datagram is dropped, each direction
    jitter_s: float  # uniform extra delay 0..jitter_s, each direction
    rng: random.Random
    up: LinkStats = field(default_factory=LinkStats)  # vehicle -> GCS
    down: LinkStats = field(default_factory=LinkStats)  # GCS -> vehicle
    _vehicle: tuple[str, int] | None = None
    _to_gcs: asyncio.DatagramTransport | None = None
    _to_vehicle: asyncio.DatagramTransport | None = None
    _pending: set[asyncio.TimerHandle] = field(default_factory=set)

    def _deliver(self, transport: asyncio.DatagramTransport, data: bytes, addr, stats) -> None:
        if self.rng.random() < self.loss:
            stats.dropped += 1
            return
        stats.forwarded += 1
        delay = self.rng.uniform(0.0, self.jitter_s) if self.jitter_s > 0 else 0.0
        if delay <= 0:
            self._send(transport, data, addr)
            return
        handle: asyncio.TimerHandle

        def later() -> None:
            self._pending.discard(handle)
            self._send(transport, data, addr)

        handle = asyncio.get_running_loop().call_later(delay, later)
        self._pending.add(handle)

    @staticmethod
    def _send(transport: asyncio.DatagramTransport, data: bytes, addr) -> None:
        if not transport.is_closing():
            try:
                transport.sendto(data, addr)
            except OSError:
                pass  # the far end is gone (a vehicle stopped): as a radio, drop it

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        link = self

        class FromVehicle(asyncio.DatagramProtocol):
            def datagram_received(self, data: bytes, addr) -> None:
                link._vehicle = addr
                if link._to_gcs is not None:
                    link._deliver(link._to_gcs, data, ("127.0.0.1", link.gcs_port), link.up)

        class FromGcs(asyncio.DatagramProtocol):
            def datagram_received(self, data: bytes, addr) -> None:
                if addr[1] != link.gcs_port:
                    return  # only the GCS talks to this side
                if link._vehicle is not None and link._to_vehicle is not None:
                    link._deliver(link._to_vehicle, data, link._vehicle, link.down)

        self._to_vehicle, _ = await loop.create_datagram_endpoint(
            FromVehicle, local_addr=("127.0.0.1", self.listen_port)
        )
        # Unconnected (sendto): a GCS that has closed its port is not an error here.
        self._to_gcs, _ = await loop.create_datagram_endpoint(
            FromGcs, local_addr=("127.0.0.1", 0)
        )

    def close(self) -> None:
        for handle in self._pending:
            handle.cancel()
        self._pending.clear()
        for t in (self._to_vehicle, self._to_gcs):
            if t is not None:
                t.close()


class LossyProxy:
    """Lossy links for vehicles 0..count-1 (PX4 SITL offboard ports), on the running loop."""

    def __init__(
        self, count: int, *, gcs_base_port: int, loss: float, jitter_s: float = 0.0, seed: int = 0
    ) -> None:
        rng = random.Random(seed)
        self.links = [
            LossyLink(14540 + i, gcs_base_port + i, loss, jitter_s, random.Random(rng.random()))
            for i in range(count)
        ]
        self.gcs_connections = tuple(f"udpin://127.0.0.1:{gcs_base_port + i}" for i in range(count))

    async def __aenter__(self) -> LossyProxy:
        for link in self.links:
            await link.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        for link in self.links:
            link.close()

    def loss_seen(self) -> float:
        """The fraction of datagrams dropped so far, both directions together."""
        sent = sum(lk.up.forwarded + lk.up.dropped + lk.down.forwarded + lk.down.dropped
                   for lk in self.links)
        dropped = sum(lk.up.dropped + lk.down.dropped for lk in self.links)
        return dropped / sent if sent else 0.0
