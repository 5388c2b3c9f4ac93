"""Streams on the offboard link as PX4 SITL sends them, HIGHRES_IMU at 50 Hz among them,
and SET_MESSAGE_INTERVAL for each of them (rates in simulation time)."""

from __future__ import annotations

import pytest

from protocol.constants import STANDARD_GRAVITY
from protocol.mavlink import mavlink
from tests.mavclient import MavClient
from vehicle_emulator.telemetry import ONBOARD_RATES

M = mavlink
SPEED = 2.0
INSTANCE = 35
SYSID = INSTANCE + 1
HIGHRES = M.MAVLINK_MSG_ID_HIGHRES_IMU
pytestmark = pytest.mark.timeout(120)


def rate(c: MavClient, mtype: str, seconds: float = 2.0) -> float:
    """Messages of ``mtype`` per simulation second, counted over ``seconds``."""
    t0 = c.boot_s()
    n = 0
    while True:
        m = c.wait((mtype, "ATTITUDE"), 5)
        if m.get_type() == "ATTITUDE":
            if m.time_boot_ms / 1000.0 >= t0 + seconds:
                return n / seconds
        else:
            n += 1


def test_highres_imu_at_50_hz_and_set_message_interval_for_every_stream(processes):
    processes.vehicle(INSTANCE, speed=SPEED)
    c = MavClient(14540 + INSTANCE, sysid=SYSID)
    try:
        c.heartbeat()
        c.wait("HEARTBEAT", 15)
        imu = c.wait("HIGHRES_IMU", 5)
        assert imu.zacc == pytest.approx(-STANDARD_GRAVITY, abs=0.05)  # at rest, level
        assert imu.abs_pressure == pytest.approx(955.5, abs=1.0)  # 488 m AMSL
        assert imu.fields_updated == 0x1FFF
        assert rate(c, "HIGHRES_IMU") == pytest.approx(50.0, rel=0.05)
        assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, HIGHRES, 1e5) == M.MAV_RESULT_ACCEPTED
        assert rate(c, "HIGHRES_IMU") == pytest.approx(10.0, rel=0.1)
        assert c.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, HIGHRES) == M.MAV_RESULT_ACCEPTED
        assert c.wait("MESSAGE_INTERVAL", 5).interval_us == 100000
        # Every stream of the link stops with -1 and comes back at its default with 0.
        streamed = sorted(ONBOARD_RATES)
        for msg_id in streamed:
            assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, -1) == M.MAV_RESULT_ACCEPTED
        c.drain()
        hb = c.wait("HEARTBEAT", 5)  # the heartbeat alone goes on (PX4: fixed 1 Hz)
        seen = set()
        while True:
            m = c.wait(tuple(M.mavlink_map[i].msgname for i in streamed) + ("HEARTBEAT",), 5)
            if m.get_type() == "HEARTBEAT":
                break
            seen.add(m.get_type())
        assert hb and not seen, seen
        for msg_id in streamed:
            assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 0) == M.MAV_RESULT_ACCEPTED
        assert rate(c, "HIGHRES_IMU") == pytest.approx(50.0, rel=0.05)
        assert rate(c, "LOCAL_POSITION_NED") == pytest.approx(30.0, rel=0.05)
        # A message the link does not stream by default starts when asked for.
        vfr = M.MAVLINK_MSG_ID_VFR_HUD
        assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, vfr, 2e5) == M.MAV_RESULT_ACCEPTED
        assert rate(c, "VFR_HUD") == pytest.approx(5.0, rel=0.1)
        assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 1e5) == M.MAV_RESULT_FAILED
    finally:
        c.close()
