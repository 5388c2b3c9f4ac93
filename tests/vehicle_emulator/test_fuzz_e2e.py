"""100,000 hostile frames against a hovering vehicle process (real UDP, loopback).

Random bytes, frame-like garbage, truncated and corrupted frames, valid frames with
NaN/inf/huge fields, frames for other systems (including LAND, terminate and
force-disarm), MAVLink 1 frames, several frames per datagram. The vehicle must hold
its position (drift <= 0.05 m), acknowledge every COMMAND_LONG/COMMAND_INT that has a
valid CRC and is addressed to it, and keep its log small.

Pacing: frames go in batches of ~100 datagrams, each closed by a PING whose echo says
the vehicle has read the batch (so the kernel never drops frames for want of buffer).
"""

from __future__ import annotations

import math
import os
import random
import time

import pytest

from protocol.mavlink import mavlink
from protocol.px4 import DEFAULT_ORIGIN, FlightMode
from tests.mavclient import MavClient, RawPeer, pack_frame

M = mavlink
SPEED = 2.0
FRAMES = 100_000
BATCH = 100
MAX_DRIFT_M = 0.05
MAX_LOG_BYTES = 64 * 1024
pytestmark = pytest.mark.timeout(240)
NAN, INF = math.nan, math.inf
HOSTILE = (NAN, INF, -INF, 3.4e38, -3.4e38)
HOSTILE_NONFINITE = (NAN, INF, -INF)
# Commands whose every parameter is hostile: none of these may act on such parameters.
SAFE_COMMANDS = (
    M.MAV_CMD_COMPONENT_ARM_DISARM,
    M.MAV_CMD_DO_SET_MODE,
    M.MAV_CMD_GET_MESSAGE_INTERVAL,
    M.MAV_CMD_SET_MESSAGE_INTERVAL,
    M.MAV_CMD_REQUEST_MESSAGE,
    M.MAV_CMD_DO_SET_MISSION_CURRENT,
    M.MAV_CMD_DO_CHANGE_SPEED,
    31999,  # unknown
    40001,  # unknown
)
# What a stranger would love to do to the vehicle: only ever sent to another sysid,
# truncated or corrupted.
DANGEROUS = (
    (M.MAV_CMD_NAV_LAND, (0, 0, 0, 0, 0, 0, 0)),
    (M.MAV_CMD_DO_FLIGHTTERMINATION, (1, 0, 0, 0, 0, 0, 0)),
    (M.MAV_CMD_COMPONENT_ARM_DISARM, (0, 21196, 0, 0, 0, 0, 0)),
    (M.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0, 0, 0, 0, 0, 0, 0)),
    (M.MAV_CMD_DO_SET_MODE, (1, 4, 6, 0, 0, 0, 0)),
)


class Fuzzer:
    def __init__(self, seed: int, sysid: int = 1) -> None:
        self.rng = random.Random(seed)
        self.sysid = sysid
        self.seq = 0
        self.commands_addressed = 0
        self.param_names = ["MPC_XY_P", "MIS_TAKEOFF_ALT", "COM_OF_LOSS_T", "MAV_SYS_ID", "NOPE"]

    def _p(self, k: int = 7) -> list[float]:
        return [self.rng.choice(HOSTILE) for _ in range(k)]

    def _frame(self, msg, mavlink1: bool = False) -> bytes:
        self.seq += 1
        return pack_frame(msg, 246, 190, seq=self.seq, mavlink1=mavlink1)

    def _dangerous(self, target: int):
        cmd, p = self.rng.choice(DANGEROUS)
        if self.rng.random() < 0.3:
            mask = 0b0000_1101_1111_1000
            return M.MAVLink_set_position_target_local_ned_message(
                0, target, 1, 1, mask, 30.0, 30.0, -1.0, 0, 0, 0, 0, 0, 0, 0, 0
            )
        return M.MAVLink_command_long_message(target, 1, cmd, 0, *p)

    def _hostile_addressed(self):
        """A valid frame for us with hostile fields; counts the commands among them."""
        r = self.rng.random()
        tgt = self.rng.choice((0, self.sysid))
        if r < 0.45:
            self.commands_addressed += 1
            cmd = self.rng.choice(SAFE_COMMANDS)
            return M.MAVLink_command_long_message(tgt, 0, cmd, self.rng.randint(0, 255), *self._p())
        if r < 0.6:
            self.commands_addressed += 1
            cmd = self.rng.choice(SAFE_COMMANDS)
            x, y = self.rng.randint(-(2**31), 2**31 - 1), self.rng.randint(-(2**31), 2**31 - 1)
            return M.MAVLink_command_int_message(
                tgt, 0, self.rng.randint(0, 20), cmd, 0, 0, *self._p(4), x, y, self._p(1)[0]
            )
        if r < 0.75:
            v = self._p(11)
            return M.MAVLink_set_position_target_local_ned_message(
                self.rng.randint(0, 2**32 - 1), tgt, 0, self.rng.choice((1, 8, 7)),
                self.rng.randint(0, 0xFFFF), *v
            )
        if r < 0.85:
            q = self._p(4)
            return M.MAVLink_set_attitude_target_message(
                0, tgt, 0, self.rng.randint(0, 255), q, *self._p(4)
            )
        if r < 0.95:
            name = self.rng.choice(self.param_names).encode()
            return M.MAVLink_param_set_message(
                tgt, 0, name, self.rng.choice(HOSTILE_NONFINITE), M.MAV_PARAM_TYPE_REAL32
            )
        return M.MAVLink_param_request_read_message(tgt, 0, b"", self.rng.randint(-32768, 32767))

    def datagram(self) -> tuple[bytes, bool]:
        """One hostile datagram, and whether it may go to the offboard link too (it can
        never be a valid frame addressed to us)."""
        rng = self.rng
        r = rng.random()
        if r < 0.18:
            return rng.randbytes(rng.randint(1, 300)), True
        if r < 0.28:
            return bytes([rng.choice((0xFD, 0xFE))]) + rng.randbytes(rng.randint(1, 300)), True
        if r < 0.42:
            frame = self._frame(self._dangerous(self.sysid))
            return frame[: rng.randint(1, len(frame) - 1)], True
        if r < 0.50:
            frame = bytearray(self._frame(self._dangerous(self.sysid)))
            i = rng.randint(1, len(frame) - 1)
            frame[i] ^= rng.randint(1, 255)
            return bytes(frame), True
        if r < 0.65:
            return self._frame(self._dangerous(rng.randint(2, 254))), True
        if r < 0.70:
            frame = self._frame(self._dangerous(rng.randint(2, 254)), mavlink1=True)
            return frame, True
        if r < 0.75:
            frame = self._frame(self._hostile_addressed(), mavlink1=True)
            return frame, False
        if r < 0.80:
            parts = [self._frame(self._dangerous(rng.randint(2, 254))) for _ in range(2)]
            parts.append(self._frame(self._hostile_addressed()))
            return b"".join(parts), False
        return self._frame(self._hostile_addressed()), False


def _hover(c: MavClient) -> None:
    c.wait("HEARTBEAT", 10)
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    alt = DEFAULT_ORIGIN[2] + 5.0
    assert (
        c.command(M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, alt)
        == M.MAV_RESULT_ACCEPTED
    )
    c.wait("HEARTBEAT", 30, lambda h: h.custom_mode == FlightMode.HOLD and h.base_mode & 128)
    start = c.boot_s()
    c.wait("ATTITUDE", 20, lambda m: m.time_boot_ms / 1000 >= start + 4.0)  # settle in Hold


def _position(c: MavClient):
    m = c.wait("LOCAL_POSITION_NED", 5)
    return (m.x, m.y, m.z)


def test_hundred_thousand_hostile_frames(processes):
    p = processes.vehicle(0, SPEED)
    c = MavClient(14540, sysid=1)
    peer = RawPeer(18570)  # hostile traffic on the GCS link, and some on the offboard one
    try:
        _hover(c)
        c.drain()
        ref = _position(c)
        fz = Fuzzer(seed=5)
        acks = sent = batches = 0
        drift = 0.0
        t0 = time.monotonic()
        while sent < FRAMES:
            for _ in range(BATCH):
                data, anywhere = fz.datagram()
                peer.send(data, 14580 if anywhere and fz.rng.random() < 0.3 else None)
                sent += 1
            batches += 1
            peer.send(pack_frame(M.MAVLink_ping_message(batches, batches, 0, 0), 246, 190))
            deadline = time.monotonic() + 10
            echoed = False
            while not echoed and time.monotonic() < deadline:
                for m in peer.recv_ready(0.05):  # at once when the echo is in
                    t = m.get_type()
                    if t == "COMMAND_ACK" and m.target_system == 246:
                        acks += 1
                    elif t == "PING" and m.seq == batches and m.target_system == 246:
                        echoed = True
            assert echoed, f"batch {batches}: the vehicle stopped answering"
            while (m := c.recv(0)) is not None:
                if m.get_type() == "LOCAL_POSITION_NED":
                    drift = max(drift, math.dist((m.x, m.y, m.z), ref))
        wall = time.monotonic() - t0
        for m in peer.recv_all(0.3):
            if m.get_type() == "COMMAND_ACK" and m.target_system == 246:
                acks += 1
        final = _position(c)
        drift = max(drift, math.dist(final, ref))
        hb = c.wait("HEARTBEAT", 5)
        log_bytes = os.path.getsize(processes.logs[p.pid])
        print(
            f"{sent} hostile datagrams in {wall:.1f} s; {fz.commands_addressed} addressed "
            f"commands, {acks} ACKs; drift {drift * 1000:.1f} mm; vehicle log {log_bytes} bytes"
        )
        assert hb.custom_mode == FlightMode.HOLD and hb.base_mode & 128  # still armed, in Hold
        assert drift <= MAX_DRIFT_M
        assert acks == fz.commands_addressed
        assert log_bytes < MAX_LOG_BYTES
        assert "Traceback" not in processes.log(p)
    finally:
        peer.close()
        c.close()
