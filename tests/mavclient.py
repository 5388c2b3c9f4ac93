"""A small pymavlink client for tests: waits on messages, sends commands and setpoint streams.

It talks to a vehicle exactly as a GCS would, over real UDP on loopback.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable

from protocol.mavlink import mavlink, mavutil
from protocol.mavsign import now_timestamp

M = mavlink


class MavClient:
    """A GCS-side endpoint on 127.0.0.1:port. A reader thread drains the socket all the
    time (an unread UDP socket overflows within a second at vehicle rates and then drops
    exactly the frames a test waits for); ``wait`` consumes what it queued, in order."""

    def __init__(
        self,
        port: int,
        sysid: int = 1,
        source_system: int = 245,
        source_component: int = 190,
        signing_key: bytes | None = None,
        link_id: int = 0,
    ) -> None:
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}",
            source_system=source_system,
            source_component=source_component,
        )
        if signing_key is not None:
            # pymavlink signs what it sends and drops what is not signed with the key.
            self.conn.setup_signing(signing_key, sign_outgoing=True, link_id=link_id)
        self.sysid = sysid
        self.lock = threading.Lock()
        self.last: dict[str, object] = {}
        self.texts: list[str] = []
        self._queue: deque = deque(maxlen=100_000)
        self._cv = threading.Condition()
        self._closed = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while not self._closed.is_set():
            try:
                m = self.conn.recv_match(blocking=True, timeout=0.1)
            except OSError:
                if self._closed.is_set():
                    return
                continue
            if m is None:
                continue
            with self._cv:
                self.last[m.get_type()] = m
                if m.get_type() == "STATUSTEXT":
                    self.texts.append(m.text)
                self._queue.append(m)
                self._cv.notify_all()

    def close(self) -> None:
        self._closed.set()
        self._reader.join(2.0)
        self.conn.close()

    def recv(self, timeout: float):
        """The next queued message, or None after timeout (wall s)."""
        deadline = time.monotonic() + timeout
        with self._cv:
            while not self._queue:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cv.wait(left)
            return self._queue.popleft()

    def wait(
        self,
        mtype: str | tuple[str, ...],
        timeout: float = 10.0,
        cond: Callable[[object], bool] | None = None,
    ):
        types = (mtype,) if isinstance(mtype, str) else mtype
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            m = self.recv(left)
            if m is None or m.get_type() not in types:
                continue
            if m.get_srcSystem() != self.sysid:
                continue
            if cond is None or cond(m):
                return m
        raise TimeoutError(f"no {types} within {timeout} s")

    def drain(self) -> None:
        """Forget what queued up so far: later waits see only fresh frames."""
        with self._cv:
            self._queue.clear()

    def boot_s(self) -> float:
        """The vehicle's current simulation time, from the next fresh timestamped message."""
        self.drain()
        m = self.wait(("ATTITUDE", "LOCAL_POSITION_NED"), 5.0)
        return m.time_boot_ms / 1000.0

    def heartbeat(self) -> None:
        """Say hello as a GCS: the vehicle answers the address it heard last."""
        self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))

    def send(self, msg) -> None:
        with self.lock:
            self.conn.mav.send(msg)

    def command(self, command: int, *params: float, timeout: float = 0.5, tries: int = 3) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        for _ in range(tries):
            self.send(M.MAVLink_command_long_message(self.sysid, 1, command, 0, *p))
            try:
                ack = self.wait("COMMAND_ACK", timeout, lambda a: a.command == command)
                return ack.result
            except TimeoutError:
                continue
        raise TimeoutError(f"no COMMAND_ACK for {command}")

    def set_mode(self, main: int, sub: int = 0) -> int:
        return self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)


class SetpointStream:
    """Sends a (changeable) setpoint at a fixed wall rate from a thread."""

    def __init__(self, client: MavClient, make: Callable[[], object], rate_hz: float) -> None:
        self.client, self.make, self.period = client, make, 1.0 / rate_hz
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> SetpointStream:
        if not self._thread.is_alive() and not self._stop.is_set():
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2.0)

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self.client.send(self.make())


def position_target(
    sysid: int,
    x: float,
    y: float,
    z: float,
    yaw: float = math.nan,
    frame: int = M.MAV_FRAME_LOCAL_NED,
):
    mask = 0b0000_1101_1111_1000 if math.isnan(yaw) else 0b0000_1001_1111_1000
    return M.MAVLink_set_position_target_local_ned_message(
        0, sysid, 1, frame, mask, x, y, z, 0, 0, 0, 0, 0, 0, 0 if math.isnan(yaw) else yaw, 0
    )


def velocity_target(
    sysid: int, vx: float, vy: float, vz: float, frame: int = M.MAV_FRAME_LOCAL_NED
):
    mask = 0b0000_1101_1100_0111  # use velocity only: position, acceleration, yaw, yaw rate ignored
    return M.MAVLink_set_position_target_local_ned_message(
        0, sysid, 1, frame, mask, 0, 0, 0, vx, vy, vz, 0, 0, 0, 0, 0
    )


def attitude_target(sysid: int, q: tuple[float, float, float, float], thrust: float):
    return M.MAVLink_set_attitude_target_message(0, sysid, 1, 0b0000_0111, list(q), 0, 0, 0, thrust)


def pack_frame(
    msg,
    src_system: int = 245,
    src_component: int = 190,
    *,
    key: bytes | None = None,
    link_id: int = 0,
    timestamp: int | None = None,
    mavlink1: bool = False,
    seq: int = 0,
) -> bytes:
    """One raw frame of ``msg`` as a given sender, signed with ``key`` if given (at
    ``timestamp``, default now), or as MAVLink 1: for rogue, replay and fuzz tests."""
    mav = M.MAVLink(None, srcSystem=src_system, srcComponent=src_component)
    mav.seq = seq & 0xFF
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = link_id
        mav.signing.timestamp = now_timestamp() if timestamp is None else timestamp
    return bytes(msg.pack(mav, force_mavlink1=mavlink1))


class RawPeer:
    """A bare UDP socket on 127.0.0.1 (ephemeral port) that sends raw datagrams to a
    vehicle port and counts what comes back: a rogue or fuzzing client."""

    def __init__(self, port: int, rcvbuf: int = 4 << 20) -> None:
        import socket

        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.bind(("127.0.0.1", 0))
        self.dest = ("127.0.0.1", port)
        self.bytes_out = 0
        self.bytes_in = 0
        self.parser = M.MAVLink(None)
        self.parser.robust_parsing = True

    def send(self, data: bytes, port: int | None = None) -> None:
        self.sock.sendto(data, self.dest if port is None else ("127.0.0.1", port))
        self.bytes_out += len(data)

    def recv_ready(self, timeout: float) -> list:
        """Messages of the datagrams waiting now, or of the first to arrive within
        ``timeout`` s and those behind it (returns as soon as one came)."""
        import select

        out: list = []
        wait = timeout
        while select.select([self.sock], [], [], wait)[0]:
            data, _ = self.sock.recvfrom(65535)
            self.bytes_in += len(data)
            out += [m for m in (self.parser.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]
            wait = 0.0
        return out

    def recv_all(self, timeout: float) -> list:
        """Messages of every datagram arriving within the next ``timeout`` s."""
        import select

        out: list = []
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            ready, _, _ = select.select([self.sock], [], [], left)
            if not ready:
                break
            data, _ = self.sock.recvfrom(65535)
            self.bytes_in += len(data)
            out += [m for m in (self.parser.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]
        return out

    def close(self) -> None:
        self.sock.close()


def manual_control(sysid: int, x: int = 0, y: int = 0, z: int = 500, r: int = 0):
    """A joystick frame as a GCS sends it: x pitch, y roll, r yaw in -1000..1000 and, as
    PX4 reads it, z throttle in 0..1000 with 500 at the centre."""
    return M.MAVLink_manual_control_message(sysid, x, y, z, r, 0)


def takeoff_and_hold(c: MavClient, altitude: float, origin_alt: float = 488.0) -> None:
    """Arm, NAV_TAKEOFF to ``altitude`` above home (at the origin) and wait for Hold."""
    from protocol.px4 import FlightMode  # local: keep this module's imports minimal

    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    nan = math.nan
    result = c.command(M.MAV_CMD_NAV_TAKEOFF, nan, nan, nan, nan, nan, nan, origin_alt + altitude)
    assert result == M.MAV_RESULT_ACCEPTED
    c.wait("HEARTBEAT", 30, lambda h: h.custom_mode == FlightMode.TAKEOFF)
    c.wait("HEARTBEAT", 60, lambda h: h.custom_mode == FlightMode.HOLD)
