"""The vehicle process: paces the model at a speed factor and serves its MAVLink links.

Simulation time advances K times faster than wall time (like
PX4_SIM_SPEED_FACTOR). The loop steps the model to the simulation time due,
sends the telemetry due, and sleeps in select() on the sockets until the next
step, so incoming setpoints are applied within one step.
"""

from __future__ import annotations

import logging
import select
import signal
import socket
import time
from dataclasses import dataclass, field

from protocol.geodesy import GeoOrigin
from protocol.mavlink import mavlink
from protocol.px4 import (
    DEFAULT_ORIGIN,
    GCS_LOCAL_PORT,
    GCS_REMOTE_PORT,
    OFFBOARD_LOCAL_PORT,
    OFFBOARD_REMOTE_PORT,
)

from .dynamics import STEP_S
from .endpoint import Link, MessageHandler
from .params import ParamStore
from .signing import VehicleSigning
from .telemetry import (
    HEARTBEAT_INTERVAL_S,
    NORMAL_RATES,
    ONBOARD_RATES,
    StreamTable,
    TelemetryBuilder,
)
from .vehicle import VehicleModel

log = logging.getLogger(__name__)

MAX_LAG_S = 0.25  # wall seconds behind schedule before the loop gives up catching up


class PortInUse(OSError):
    """A PX4 SITL port of this instance is taken (another vehicle, another run)."""
    def __init__(self, host: str, port: int) -> None:
        super().__init__(f"UDP port {port} on {host} is already in use")
        self.port = port


@dataclass
class VehicleConfig:
    """What one vehicle process is started with: instance, home, origin, speed, links, world."""

    instance: int = 0
    home_en: tuple[float, float] = (0.0, 0.0)  # spawn point, world ENU (east, north) m
    origin: GeoOrigin = field(default_factory=lambda: GeoOrigin(*DEFAULT_ORIGIN))
    speed: float = 1.0
    bind_host: str = "127.0.0.1"
    remote_host: str = "127.0.0.1"
    params: dict[str, float] = field(default_factory=dict)
    signing_key: bytes | None = field(default=None, repr=False)  # MAVLink 2 signing, 32 bytes

    @property
    def sysid(self) -> int:
        return self.instance + 1


def _bind(host: str, port: int) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as e:
        sock.close()
        raise PortInUse(host, port) from e
    sock.setblocking(False)
    return sock


class VehicleProcess:
    """The process shell around a VehicleModel: paces it, runs its MAVLink links and world link."""
    def __init__(self, cfg: VehicleConfig, world_link=None) -> None:
        self.cfg = cfg
        params = ParamStore()
        params.set("MAV_SYS_ID", cfg.sysid)
        for name, value in cfg.params.items():
            params.set(name, value)
        self.vehicle = VehicleModel(params)
        self.telemetry = TelemetryBuilder(self.vehicle, cfg.sysid, cfg.origin, cfg.home_en)
        self.handler = MessageHandler(
            self.vehicle, self.telemetry, cfg.origin, cfg.home_en, cfg.sysid
        )
        i = cfg.instance
        self.signing = VehicleSigning(cfg.signing_key)
        offboard_sock = _bind(cfg.bind_host, OFFBOARD_LOCAL_PORT + i)
        try:
            gcs_sock = _bind(cfg.bind_host, GCS_LOCAL_PORT + i)
        except PortInUse:
            offboard_sock.close()
            raise
        self.links = [
            Link(
                "offboard",
                offboard_sock,
                (cfg.remote_host, OFFBOARD_REMOTE_PORT + i),
                cfg.sysid,
                StreamTable(ONBOARD_RATES),
                signing=self.signing,
                link_id=0,
            ),
            Link(
                "gcs",
                gcs_sock,
                (cfg.remote_host, GCS_REMOTE_PORT),
                cfg.sysid,
                StreamTable(NORMAL_RATES),
                signing=self.signing,
                link_id=1,
            ),
        ]
        self.handler.links = self.links
        self.world_link = world_link
        self._by_sock = {link.sock: link for link in self.links}
        self._stop = False
        self._next_heartbeat = 0.0
        self.lag_events = 0

    def stop(self, *_args) -> None:
        self._stop = True

    def close(self) -> None:
        for link in self.links:
            link.sock.close()

    def run(self) -> None:
        signal.signal(signal.SIGTERM, self.stop)
        signal.signal(signal.SIGINT, self.stop)
        v, k = self.vehicle, self.cfg.speed
        log.info(
            "vehicle %d (sysid %d) up: offboard %d->%d, gcs %d->%d, speed %gx",
            self.cfg.instance,
            self.cfg.sysid,
            OFFBOARD_LOCAL_PORT + self.cfg.instance,
            OFFBOARD_REMOTE_PORT + self.cfg.instance,
            GCS_LOCAL_PORT + self.cfg.instance,
            GCS_REMOTE_PORT,
            k,
        )
        if self.signing.enabled:
            log.info("MAVLink 2 signing on: unsigned frames are refused (but RADIO_STATUS etc.)")
        wall0 = time.monotonic()
        sim0 = v.now
        socks = [link.sock for link in self.links]
        try:
            while not self._stop:
                due = sim0 + (time.monotonic() - wall0) * k
                behind = (due - v.now) / k
                if behind > MAX_LAG_S:
                    # Cannot sustain this speed: slip the schedule instead of bursting.
                    self.lag_events += 1
                    if self.lag_events == 1:
                        log.warning("cannot keep up with speed %gx; simulation runs slower", k)
                    wall0 += behind - STEP_S / k
                    due = sim0 + (time.monotonic() - wall0) * k
                while v.now + STEP_S * 0.5 <= due and not self._stop:
                    self._step()
                    self._receive(socks, 0.0)
                wait = (v.now + STEP_S - due) / k
                self._receive(socks, max(wait, 0.0))
        finally:
            self.close()
            log.info("vehicle %d stopped at t=%.2f s", self.cfg.instance, v.now)

    def _step(self) -> None:
        v = self.vehicle
        force = (0.0, 0.0, 0.0)
        if self.world_link is not None:
            force = self.world_link.external_force(v)
        v.step(force)
        now = v.now
        for severity, text in v.commander.take_events():
            for link in self.links:
                link.send(self.telemetry.statustext(severity, text))
        for msg in self.telemetry.mission_events():
            for link in self.links:
                link.send(msg)
        if now >= self._next_heartbeat:
            self._next_heartbeat += HEARTBEAT_INTERVAL_S
            hb = self.telemetry.heartbeat()
            for link in self.links:
                link.send(hb)
        for link in self.links:
            for msg_id in link.streams.due(now):
                link.send(self.telemetry.build(msg_id))
            self.handler.pump_params(link)
        if self.world_link is not None:
            self.world_link.after_step(v)

    def _receive(self, socks: list[socket.socket], timeout: float) -> None:
        try:
            ready, _, _ = select.select(socks, [], [], timeout)
        except InterruptedError:
            return
        for sock in ready:
            link = self._by_sock[sock]
            for _ in range(256):  # bounded: a flood cannot starve the physics
                try:
                    data, addr = sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    continue  # ICMP errors from earlier sends surface here
                for msg in link.parse(data, addr):
                    self.handler.handle(link, msg, addr)
            link.summarize()


__all__ = ["PortInUse", "VehicleConfig", "VehicleProcess", "mavlink"]
