"""Links answer whom they should (vehicle_emulator.endpoint.Link), over real UDP.

A second socket cannot steal the telemetry with garbage or with frames for another
system; replies are rate-limited so a request cannot be amplified; NaN commands get
an ACK; bad frames log one line, not one per frame.
"""

from __future__ import annotations

import math
import os
import random
import time

import pytest

from protocol.mavlink import mavlink
from tests.mavclient import MavClient, RawPeer, pack_frame

M = mavlink
SPEED = 4.0
pytestmark = pytest.mark.timeout(120)
NAN = math.nan


@pytest.fixture
def vehicle(processes):
    p = processes.vehicle(0, SPEED)
    c = MavClient(14540, sysid=1)
    try:
        c.wait("HEARTBEAT", 10)
        yield processes, p, c
    finally:
        c.close()


def _count_frames(c: MavClient, seconds: float) -> int:
    c.drain()
    n, end = 0, time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        if c.recv(left) is not None:
            n += 1
    return n


def _hostile_datagrams(rng: random.Random, n: int) -> list[bytes]:
    """Garbage, truncated frames and valid frames addressed to sysid 7 (not ours)."""
    hb_vehicle = M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 0, 0, 0, 3)
    out = []
    for i in range(n):
        k = i % 4
        if k == 0:
            out.append(rng.randbytes(rng.randint(1, 280)))
        elif k == 1:
            cmd = M.MAVLink_command_long_message(7, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1,
                                                 0, 0, 0, 0, 0, 0)
            out.append(pack_frame(cmd, 246, 190, seq=i))
        elif k == 2:
            frame = pack_frame(M.MAVLink_param_request_list_message(1, 1), 246, 190, seq=i)
            out.append(frame[: rng.randint(1, len(frame) - 1)])  # truncated
        else:
            out.append(pack_frame(hb_vehicle, 7, 1, seq=i))  # another vehicle's heartbeat
    return out


def test_flood_from_a_second_socket_does_not_steal_telemetry(vehicle):
    processes, p, c = vehicle
    c.heartbeat()
    before = _count_frames(c, 2.0)
    rogue = RawPeer(14580)
    rng = random.Random(12)
    flood = _hostile_datagrams(rng, 4000)
    received = 0
    c.drain()
    t0 = time.monotonic()
    for i in range(0, len(flood), 100):  # 2000 datagrams/s for 2 s
        for d in flood[i : i + 100]:
            rogue.send(d)
        while time.monotonic() < t0 + (i + 100) / 2000:
            if c.recv(0.01) is not None:
                received += 1
    while time.monotonic() < t0 + 2.0:
        if c.recv(0.01) is not None:
            received += 1
    heard_by_rogue = rogue.recv_all(0.5)
    rogue.close()
    print(f"telemetry frames in 2 s: {before} before, {received} during the flood")
    assert before > 300
    assert received >= 0.8 * before
    assert heard_by_rogue == []
    log = processes.log(p)
    assert "Traceback" not in log
    assert log.count("offboard link: dropped a frame") <= 2  # bad_frame, unknown_msg


def test_param_list_flood_is_not_amplified(vehicle):
    processes, p, c = vehicle
    peer = RawPeer(18570)
    req = pack_frame(M.MAVLink_param_request_list_message(1, 1), 246, 190)
    peer.send(req)
    first = [m for m in peer.recv_all(1.5) if m.get_type() == "PARAM_VALUE"]
    assert len(first) == first[0].param_count > 100  # one request: the full list
    single = peer.bytes_in / peer.bytes_out
    peer.bytes_in = peer.bytes_out = 0
    for _ in range(10):  # 500 requests over 2 s
        for _ in range(50):
            peer.send(req)
        peer.recv_all(0.2)
    peer.recv_all(0.5)
    factor = peer.bytes_in / peer.bytes_out
    print(f"amplification: single request {single:.0f}x, flood of 500 {factor:.2f}x")
    peer.close()
    assert factor < 3.0


def test_nan_commands_are_acknowledged_without_tracebacks(vehicle):
    processes, p, c = vehicle
    assert c.command(M.MAV_CMD_DO_SET_MODE, NAN, NAN, NAN) == M.MAV_RESULT_DENIED
    assert c.command(M.MAV_CMD_DO_SET_MODE, 1, NAN, 0) == M.MAV_RESULT_DENIED
    assert c.command(M.MAV_CMD_DO_SET_MODE, math.inf, 4, 3) == M.MAV_RESULT_DENIED
    assert c.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, NAN) == M.MAV_RESULT_DENIED
    assert c.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, 1e30) == M.MAV_RESULT_DENIED
    assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, NAN, NAN) == M.MAV_RESULT_DENIED
    assert c.command(M.MAV_CMD_REQUEST_MESSAGE, math.inf) == M.MAV_RESULT_DENIED
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, NAN) == M.MAV_RESULT_DENIED
    # Still a live vehicle that obeys good commands.
    assert c.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, 30) == M.MAV_RESULT_ACCEPTED
    assert "Traceback" not in processes.log(p)
    assert os.path.getsize(processes.logs[p.pid]) < 4096
