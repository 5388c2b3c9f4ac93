"""The vehicle process over real UDP, driven by pymavlink as a GCS or companion would."""

from __future__ import annotations

import math
import os
import random
import socket
import subprocess
import sys
import time

import pytest

from protocol.frames import quat_from_euler
from protocol.geodesy import GeoOrigin
from protocol.mavlink import mavlink
from protocol.px4 import DEFAULT_ORIGIN, FlightMode, MainMode
from tests.mavclient import (
    MavClient,
    SetpointStream,
    attitude_target,
    position_target,
    velocity_target,
)

M = mavlink
SPEED = 4.0
pytestmark = pytest.mark.timeout(120)


@pytest.fixture
def client(request):
    clients = []

    def make(instance: int = 0) -> MavClient:
        c = MavClient(14540 + instance, sysid=instance + 1)
        clients.append(c)
        return c

    yield make
    for c in clients:
        c.close()


def sim_wait(c: MavClient, seconds: float) -> None:
    """Wait `seconds` of the vehicle's simulation time, read from its telemetry."""
    start = c.boot_s()
    c.wait("ATTITUDE", seconds / SPEED * 4 + 10, lambda m: m.time_boot_ms / 1000 >= start + seconds)


def takeoff(c: MavClient, altitude: float = 5.0) -> None:
    c.wait("HEARTBEAT", 10)
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    nan = math.nan
    assert (
        c.command(M.MAV_CMD_NAV_TAKEOFF, nan, nan, nan, nan, nan, nan, DEFAULT_ORIGIN[2] + altitude)
        == M.MAV_RESULT_ACCEPTED
    )
    c.wait("HEARTBEAT", 30, lambda h: h.custom_mode == FlightMode.HOLD and h.base_mode & 128)
    sim_wait(c, 3.0)
    lp = c.wait("LOCAL_POSITION_NED", 5)
    assert -lp.z == pytest.approx(altitude, abs=0.3)


def start_offboard(c: MavClient, make, rate_hz: float = 20.0) -> SetpointStream:
    stream = SetpointStream(c, make, rate_hz).__enter__()
    sim_wait(c, 1.5)
    assert c.set_mode(MainMode.OFFBOARD) == M.MAV_RESULT_ACCEPTED
    c.wait("HEARTBEAT", 5, lambda h: h.custom_mode == FlightMode.OFFBOARD)
    return stream


def test_attitude_setpoints_at_hover_thrust_hold_altitude(processes, client):
    processes.vehicle(0, speed=SPEED)
    c = client(0)
    takeoff(c)
    hover = 1.0 * 9.80665 / (4 * 5.0)  # m g / (4 T_MAX) of the default airframe
    level = quat_from_euler(0.0, 0.0, 0.0)
    stream = start_offboard(c, lambda: attitude_target(1, level, hover), rate_hz=50)
    with stream:
        z0 = c.wait("LOCAL_POSITION_NED", 5).z
        start = c.boot_s()
        worst = 0.0
        while True:
            lp = c.wait("LOCAL_POSITION_NED", 5)
            worst = max(worst, abs(lp.z - z0))
            if lp.time_boot_ms / 1000 > start + 8.0:
                break
        att = c.wait("ATTITUDE", 5)
    assert worst < 0.3, f"altitude drifted {worst:.3f} m under hover thrust"
    assert abs(att.roll) < 0.02 and abs(att.pitch) < 0.02


def test_body_frame_velocity_moves_along_the_body_axis(processes, client):
    processes.vehicle(0, speed=SPEED)
    c = client(0)
    takeoff(c)
    # Face east (yaw 90 deg), then command 1 m/s forward in BODY_NED.
    with start_offboard(c, lambda: position_target(1, 0.0, 0.0, -5.0, yaw=math.pi / 2)):
        c.wait("ATTITUDE", 20, lambda a: abs(a.yaw - math.pi / 2) < 0.03)
        sim_wait(c, 2.0)
        p0 = c.wait("LOCAL_POSITION_NED", 5)
    with SetpointStream(c, lambda: velocity_target(1, 1.0, 0.0, 0.0, M.MAV_FRAME_BODY_NED), 20):
        sim_wait(c, 8.0)
        p1 = c.wait("LOCAL_POSITION_NED", 5)
    moved_e, moved_n = p1.y - p0.y, p1.x - p0.x
    assert moved_e > 5.0, f"moved only {moved_e:.2f} m east"
    assert abs(moved_n) < 0.25 * moved_e
    assert p1.vy == pytest.approx(1.0, abs=0.15)


def test_two_instances_with_different_homes(processes, client):
    processes.vehicle(0, speed=SPEED, home=(0.0, 0.0))
    processes.vehicle(1, speed=SPEED, home=(10.0, -20.0))  # 10 m east, 20 m south
    c0, c1 = client(0), client(1)
    g0 = c0.wait("GLOBAL_POSITION_INT", 10)
    g1 = c1.wait("GLOBAL_POSITION_INT", 10)
    assert g0.get_srcSystem() == 1 and g1.get_srcSystem() == 2
    origin = GeoOrigin(*DEFAULT_ORIGIN)
    n0, e0 = origin.project(g0.lat / 1e7, g0.lon / 1e7)
    n1, e1 = origin.project(g1.lat / 1e7, g1.lon / 1e7)
    assert (n1 - n0, e1 - e0) == pytest.approx((-20.0, 10.0), abs=0.05)
    for c in (c0, c1):
        lp = c.wait("LOCAL_POSITION_NED", 5)
        assert math.hypot(lp.x, lp.y) < 1e-3 and abs(lp.z) < 1e-3
    # Each instance answers on its own ports with its own sysid.
    assert c1.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    av = c1.wait("AUTOPILOT_VERSION", 5)
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert c0.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    av0 = c0.wait("AUTOPILOT_VERSION", 5)
    assert av0.uid != av.uid


@pytest.mark.parametrize("action,expected", [(4, FlightMode.LAND), (3, FlightMode.RTL)])
def test_offboard_loss_triggers_the_configured_action(processes, client, action, expected):
    processes.vehicle(0, speed=SPEED, params={"COM_OBL_RC_ACT": action, "RTL_RETURN_ALT": 8})
    c = client(0)
    takeoff(c)
    stream = start_offboard(c, lambda: position_target(1, 1.0, 0.0, -5.0))
    stream.stop()
    stopped = c.boot_s()
    hb = c.wait("HEARTBEAT", 10, lambda h: h.custom_mode != FlightMode.OFFBOARD)
    switched = c.boot_s()
    assert hb.custom_mode == expected
    assert hb.system_status == M.MAV_STATE_CRITICAL  # armed in failsafe
    assert switched - stopped < 1.0 + 0.5
    assert any("offboard signal lost" in t for t in c.texts), c.texts
    # Disarming in the air is refused unless forced.
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert c.wait("HEARTBEAT", 5).base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED


def test_offboard_without_prior_stream_is_temporarily_rejected(processes, client):
    processes.vehicle(0, speed=SPEED)
    c = client(0)
    takeoff(c)
    assert c.set_mode(MainMode.OFFBOARD) == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196) == M.MAV_RESULT_ACCEPTED  # forced


def _fuzz_frames(rng: random.Random, valid: list[bytes], n: int):
    for i in range(n):
        kind = i % 4
        if kind == 0:
            yield bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300)))
        elif kind == 1:  # a real frame with flipped bytes (bad CRC or garbage fields)
            f = bytearray(rng.choice(valid))
            for _ in range(rng.randint(1, 4)):
                f[rng.randrange(len(f))] = rng.getrandbits(8)
            yield bytes(f)
        elif kind == 2:  # truncated frame
            f = rng.choice(valid)
            yield f[: rng.randint(1, len(f) - 1)]
        else:  # several frames glued, one of them mutated
            f = bytearray(b"".join(rng.choice(valid) for _ in range(3)))
            f[rng.randrange(len(f))] ^= 0xFF
            yield bytes(f)


def test_fuzz_both_ports_keeps_hover_and_answers(processes, client):
    processes.vehicle(0, speed=SPEED)
    c = client(0)
    takeoff(c)
    hold = c.wait("LOCAL_POSITION_NED", 5)
    mav = M.MAVLink(None, 245, 190)
    nan, inf = math.nan, math.inf
    hostile = [
        # Setpoints that must be dropped: NaN, inf, FORCE bit, unknown frame, huge values.
        M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, 1, 0b110111111000, nan, 0, -5, *[0] * 8
        ),
        M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, 1, 0b110111000111, 0, 0, 0, inf, 0, 0, *[0] * 5
        ),
        M.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 512, 0, 0, 0, *[0] * 8),
        M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, 3, 0b110111111000, 0, 0, -9, *[0] * 8
        ),
        M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, 1, 0b110111111000, 1e9, 0, -5, *[0] * 8
        ),
        M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, 1, 0b110111111001, 0, 4, -5, *[0] * 8
        ),
        M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [nan, 0, 0, 0], 0, 0, 0, 0.9),
        M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 7.0),
        M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [3, 0, 0, 0], 0, 0, 0, 0.5),
        M.MAVLink_command_long_message(
            1, 1, M.MAV_CMD_DO_REPOSITION, 0, -1, 0, 0, nan, 91e0, 500, 600
        ),
        M.MAVLink_command_long_message(1, 1, 60000, 0, *[0] * 7),
        M.MAVLink_command_long_message(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, nan, inf, *[0] * 5),
        M.MAVLink_param_set_message(1, 1, b"NO_SUCH_PARAM", 1.0, 9),
        M.MAVLink_param_request_read_message(1, 1, b"", 32000),
        M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3),
    ]
    valid = [m.pack(mav) for m in hostile]
    rng = random.Random(1234)
    socks = []
    for port in (14580, 18570):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        socks.append((s, port))
    sent = 0
    for frame in _fuzz_frames(rng, valid, 5000):
        for s, port in socks:
            s.sendto(frame, ("127.0.0.1", port))
            sent += 1
        if sent % 500 == 0:
            time.sleep(0.01)  # let the vehicle breathe: UDP would drop the rest anyway
    for frame in valid:  # and every hostile message intact, on both ports
        for s, port in socks:
            s.sendto(frame, ("127.0.0.1", port))
    for s, _ in socks:
        s.close()
    assert sent == 10_000
    c.heartbeat()  # the fuzzer's valid frames took the link; a GCS heartbeat takes it back
    sim_wait(c, 2.0)
    lp = c.wait("LOCAL_POSITION_NED", 5)
    drift = math.dist((lp.x, lp.y, lp.z), (hold.x, hold.y, hold.z))
    assert drift < 0.3, f"hover moved {drift:.3f} m under fuzzing"
    hb = c.wait("HEARTBEAT", 5)
    assert hb.custom_mode == FlightMode.HOLD and hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert c.command(M.MAV_CMD_NAV_LAND) == M.MAV_RESULT_ACCEPTED
    c.wait("HEARTBEAT", 5, lambda h: h.custom_mode == FlightMode.LAND)


def test_parameter_protocol_answers_with_the_stored_value(processes, client):
    processes.vehicle(0, speed=SPEED)
    c = client(0)
    c.wait("HEARTBEAT", 10)
    c.send(M.MAVLink_param_request_list_message(1, 1))
    first = c.wait("PARAM_VALUE", 5)
    seen = {first.param_id}
    while len(seen) < first.param_count:
        seen.add(c.wait("PARAM_VALUE", 5).param_id)
    assert {"MPC_XY_P", "COM_OF_LOSS_T", "MIS_TAKEOFF_ALT", "COM_OBL_RC_ACT"} <= seen
    # A float: stored as sent.
    c.send(M.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 7.5, M.MAV_PARAM_TYPE_REAL32))
    pv = c.wait("PARAM_VALUE", 5, lambda p: p.param_id == "MIS_TAKEOFF_ALT")
    assert pv.param_value == pytest.approx(7.5) and pv.param_type == M.MAV_PARAM_TYPE_REAL32
    # An integer, PX4 byte-wise in the float field.
    import struct

    raw = struct.unpack("<f", struct.pack("<i", 4))[0]
    c.send(M.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", raw, M.MAV_PARAM_TYPE_INT32))
    pv = c.wait("PARAM_VALUE", 5, lambda p: p.param_id == "COM_OBL_RC_ACT")
    assert struct.unpack("<i", struct.pack("<f", pv.param_value))[0] == 4
    # Out of range: refused, and the answer carries the value actually kept.
    c.send(M.MAVLink_param_set_message(1, 1, b"MPC_XY_P", 99.0, M.MAV_PARAM_TYPE_REAL32))
    pv = c.wait("PARAM_VALUE", 5, lambda p: p.param_id == "MPC_XY_P")
    assert pv.param_value == pytest.approx(0.95)


def test_protocol_services_ping_missions_intervals(processes, client):
    processes.vehicle(0, speed=SPEED)
    c = client(0)
    c.wait("HEARTBEAT", 10)
    c.send(M.MAVLink_ping_message(123456, 7, 0, 0))
    ping = c.wait("PING", 5)
    assert (ping.time_usec, ping.seq, ping.target_system) == (123456, 7, 245)
    for mission_type in (0, 1, 2):  # mission, fence, rally
        c.send(M.MAVLink_mission_request_list_message(1, 1, mission_type))
        mc = c.wait("MISSION_COUNT", 5, lambda m, t=mission_type: m.mission_type == t)
        assert mc.count == 0
    assert (
        c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, 1e5)
        == M.MAV_RESULT_FAILED
    )
    assert (
        c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1)
        == M.MAV_RESULT_ACCEPTED
    )
    # Frames before the ACK were consumed waiting for it: from now on, no ATTITUDE for
    # a simulated second while LOCAL_POSITION_NED keeps coming.
    deadline = c.wait("LOCAL_POSITION_NED", 5).time_boot_ms / 1000 + 1.0
    while True:
        m = c.recv(2.0)
        assert m is not None
        assert m.get_type() != "ATTITUDE", "ATTITUDE still streamed after interval -1"
        if m.get_type() == "LOCAL_POSITION_NED" and m.time_boot_ms / 1000 > deadline:
            break
    assert c.command(60000) == M.MAV_RESULT_UNSUPPORTED
    c.send(M.MAVLink_timesync_message(0, 42))
    ts = c.wait("TIMESYNC", 5, lambda t: t.ts1 == 42)
    assert ts.tc1 > 0


def _run_cli(*args: str, timeout: float = 20.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "vehicle_emulator", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=dict(os.environ),
    )


def test_busy_port_is_a_clear_error_with_exit_code_2():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 14587))  # instance 7's offboard port
    try:
        r = _run_cli("--instance", "7")
    finally:
        s.close()
    assert r.returncode == 2
    assert "14587" in r.stderr and "in use" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--home", "1,2,3"], "--home"),
        (["--speed", "0"], "--speed"),
        (["--param", "NOT_A_PARAM=1"], "NOT_A_PARAM"),
        (["--param", "MPC_XY_P=abc"], "MPC_XY_P"),
        (["--origin", "95,8,488"], "--origin"),
    ],
)
def test_bad_option_is_a_clear_error_with_exit_code_2(args, needle):
    r = _run_cli(*args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr


def test_sequence_numbers_count_up_per_link(processes, client):
    processes.vehicle(0, speed=SPEED)
    c = client(0)
    c.wait("HEARTBEAT", 10)
    c.drain()
    seqs = [c.recv(2.0).get_seq() for _ in range(300)]
    steps = {(b - a) % 256 for a, b in zip(seqs, seqs[1:], strict=False)}
    assert steps == {1}, f"sequence steps seen: {sorted(steps)}"


def test_reposition_command_int_relative_altitude(processes, client):
    processes.vehicle(0, speed=SPEED)
    c = client(0)
    takeoff(c, 3.0)
    origin = GeoOrigin(*DEFAULT_ORIGIN)
    lat, lon = origin.reproject(4.0, -2.0)  # 4 m north, 2 m west of home
    msg = M.MAVLink_command_int_message(
        1,
        1,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        M.MAV_CMD_DO_REPOSITION,
        0,
        0,
        -1,
        0,
        0,
        math.pi / 2,
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        6.0,
    )  # 6 m above home, yaw E
    c.send(msg)
    ack = c.wait("COMMAND_ACK", 5, lambda a: a.command == M.MAV_CMD_DO_REPOSITION)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    sim_wait(c, 10.0)
    lp = c.wait("LOCAL_POSITION_NED", 5)
    assert math.dist((lp.x, lp.y, lp.z), (4.0, -2.0, -6.0)) < 0.2
    att = c.wait("ATTITUDE", 5)
    assert att.yaw == pytest.approx(math.pi / 2, abs=0.05)  # param4 in radians, as PX4
