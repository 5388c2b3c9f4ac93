"""The Fleet: N vehicles over MAVLink/UDP on one asyncio event loop.

    async with Fleet(count=4, speed_factor=4.0) as fleet:
        await fleet.wait_connected()
        for v in fleet:
            await v.arm()
            await v.takeoff(3.0)

One datagram endpoint per vehicle (PX4 SITL: listen on 14540+i), one task for
all setpoint streams, one for the GCS heartbeat (which also claims each
vehicle's link). Timing is in simulation time wherever the vehicle's
behaviour is concerned: rates (setpoints 20/50 Hz, heartbeat 1 Hz) and the
3 s link-loss threshold are simulation values and run K times faster in wall
time, K = ``speed_factor`` (the vehicles' factor; 1 with real PX4). Command
acknowledgement timeouts (3 tries x 0.5 s) and ``wait_connected`` are wall time.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Iterator, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from types import MappingProxyType

from protocol.constants import ATTITUDE_SETPOINT_RATE_HZ, POSITION_SETPOINT_RATE_HZ
from protocol.geodesy import GeoOrigin
from protocol.mavlink import mavlink
from protocol.px4 import DEFAULT_ORIGIN

from .clock import SimClock
from .config import FleetConfig
from .connection import ConnectionSpec, parse_connection, sitl_connections
from .errors import FleetError, WaitTimeout
from .events import EventBus, EventSubscription
from .setpoints import SetpointScheduler
from .state import VehicleState
from .tlog import TlogWriter, tlog_path
from .vehicle import VehicleHandle

log = logging.getLogger(__name__)
M = mavlink

Connections = Mapping[int, str | ConnectionSpec] | Sequence[str | ConnectionSpec]


def _resolve(
    connections: Connections | None, count: int | None, first_instance: int, host: str
) -> dict[int, ConnectionSpec]:
    if (connections is None) == (count is None):
        raise ValueError("give either connections or count")
    if connections is None:
        if count is None or count < 1:
            raise ValueError(f"count must be >= 1, got {count}")
        return sitl_connections(range(first_instance, first_instance + count), host)
    if isinstance(connections, Mapping):
        out = {int(k): parse_connection(v) for k, v in connections.items()}
    else:
        out = {i + 1: parse_connection(c) for i, c in enumerate(connections)}
    if not out:
        raise ValueError("no connections given")
    for sysid in out:
        if not 1 <= sysid <= 255:
            raise ValueError(f"sysid {sysid} outside 1..255")
    listening = [(c.host, c.port) for c in out.values() if c.mode == "udpin"]
    if len(set(listening)) != len(listening):
        raise ValueError("two vehicles listen on the same udpin address")
    return out


class Fleet:
    """Vehicles by sysid: ``Fleet(connections)`` or ``Fleet(count=N)`` for PX4 SITL instances.

    connections: sysid -> "udpin://host:port" | "udpout://host:port" (or a sequence,
    taken as sysids 1..n). count: SITL instances first_instance .. first_instance+count-1
    (sysid = instance + 1), listening on ``udpin://host:14540+i``; host 127.0.0.1 by
    default, 0.0.0.0 for vehicles on other machines. signing_key: 32 bytes of MAVLink 2
    signing key; every frame sent is signed with it and only frames signed with it
    (and fresh: no replays) are accepted. Vehicles need the same key (emulator:
    ``--signing-key FILE``; PX4: SETUP_SIGNING over USB). MAVSDK cannot sign.
    """

    def __init__(
        self,
        connections: Connections | None = None,
        *,
        count: int | None = None,
        first_instance: int = 0,
        host: str = "127.0.0.1",
        origin: GeoOrigin | None = None,
        speed_factor: float = 1.0,
        gcs_sysid: int = 255,
        gcs_compid: int = M.MAV_COMP_ID_MISSIONPLANNER,
        tlog_dir: str | Path | None = None,
        position_rate_hz: float = POSITION_SETPOINT_RATE_HZ,
        attitude_rate_hz: float = ATTITUDE_SETPOINT_RATE_HZ,
        heartbeat_rate_hz: float = 1.0,
        link_timeout_s: float = 3.0,
        command_timeout_s: float = 0.5,
        command_tries: int = 3,
        statustext_history: int = 20,
        message_rates: Mapping[int, float] | None = None,
        signing_key: bytes | None = None,
    ) -> None:
        self.config = FleetConfig(
            origin=origin or GeoOrigin(*DEFAULT_ORIGIN),
            speed_factor=speed_factor,
            gcs_sysid=gcs_sysid,
            gcs_compid=gcs_compid,
            tlog_dir=Path(tlog_dir) if tlog_dir is not None else None,
            position_rate_hz=position_rate_hz,
            attitude_rate_hz=attitude_rate_hz,
            heartbeat_rate_hz=heartbeat_rate_hz,
            link_timeout_s=link_timeout_s,
            command_timeout_s=command_timeout_s,
            command_tries=command_tries,
            statustext_history=statustext_history,
            message_rates=tuple((message_rates or {}).items()),
            signing_key=signing_key,
        )
        specs = _resolve(connections, count, first_instance, host)
        if gcs_sysid in specs:
            raise ValueError(f"gcs_sysid {gcs_sysid} is also a vehicle's sysid")
        self.clock = SimClock(speed_factor)
        self._bus = EventBus()
        self._scheduler = SetpointScheduler(lambda: int(self.clock.now() * 1000.0) & 0xFFFFFFFF)
        self._handles = {
            sysid: VehicleHandle(sysid, spec, self.config, self.clock, self._scheduler, self._bus)
            for sysid, spec in sorted(specs.items())
        }
        self.vehicles: Mapping[int, VehicleHandle] = MappingProxyType(self._handles)
        self._tasks: list[asyncio.Task] = []
        self._state = "new"

    # ---- lifecycle ------------------------------------------------------------
    async def __aenter__(self) -> Fleet:
        await self.start()
        return self

    async def __aexit__(self, *exc) -> None:
        await self.close()

    async def start(self) -> None:
        """Open every vehicle's endpoint and start the sender tasks."""
        if self._state != "new":
            raise FleetError(f"fleet already {self._state}")
        self._state = "started"
        self.clock.start()
        started = datetime.now(UTC)
        try:
            for h in self._handles.values():
                tlog = None
                if self.config.tlog_dir is not None:
                    tlog = TlogWriter(tlog_path(self.config.tlog_dir, h.sysid, started))
                await h.open(tlog)
        except BaseException:
            await self.close()
            raise
        loop = asyncio.get_running_loop()
        self._tasks = [
            loop.create_task(self._scheduler.run(), name="fleet-setpoints"),
            loop.create_task(self._heartbeats(), name="fleet-heartbeat"),
        ]
        log.info(
            "fleet up: %d vehicles (%s), speed factor %g",
            len(self._handles),
            ", ".join(f"{s}@{h.connection}" for s, h in self._handles.items()),
            self.clock.speed_factor,
        )

    async def close(self) -> None:
        """Stop streams and tasks, close sockets and tlogs. Idempotent."""
        if self._state == "closed":
            return
        self._state = "closed"
        for t in self._tasks:
            t.cancel()
        for h in self._handles.values():
            h.close()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        for h in self._handles.values():
            await h.wait_closed()
        self._tasks = []
        self._bus.close()
        log.info("fleet closed")

    async def _heartbeats(self) -> None:
        """GCS HEARTBEAT to every vehicle at heartbeat_rate_hz (simulation), absolute deadlines."""
        loop = asyncio.get_running_loop()
        period = self.clock.period(self.config.heartbeat_rate_hz)
        due = loop.time()
        while True:
            for h in self._handles.values():
                h.send_heartbeat()
            due += period
            now = loop.time()
            if due <= now:
                due = now + period
            await asyncio.sleep(due - now)

    # ---- access ---------------------------------------------------------------
    def __getitem__(self, sysid: int) -> VehicleHandle:
        try:
            return self._handles[sysid]
        except KeyError:
            raise KeyError(f"no vehicle with sysid {sysid} (have {list(self._handles)})") from None

    def __iter__(self) -> Iterator[VehicleHandle]:
        return iter(self._handles.values())

    def __len__(self) -> int:
        return len(self._handles)

    @property
    def states(self) -> dict[int, VehicleState]:
        return {sysid: h.state for sysid, h in self._handles.items()}

    @property
    def clocks(self) -> dict[int, tuple[bool, float | None, float]]:
        """Each vehicle's (connected, time since boot, loop time it came):
        ``VehicleHandle.clock``."""
        return {sysid: h.clock for sysid, h in self._handles.items()}

    def events(self, maxsize: int = 1000) -> EventSubscription:
        """Subscribe: an async iterator of the events published from now on."""
        return self._bus.subscribe(maxsize)

    async def wait_connected(self, timeout: float = 15.0, *, ready: bool = True) -> None:
        """Every vehicle heard (and, if ready, its world position and home known); wall s."""
        results = await asyncio.gather(
            *(h.wait_connected(timeout, ready=ready) for h in self._handles.values()),
            return_exceptions=True,
        )
        failed = [r for r in results if isinstance(r, BaseException)]
        if failed:
            for r in failed:
                if not isinstance(r, WaitTimeout):
                    raise r
            raise FleetError("; ".join(str(r) for r in failed))
