"""Follow Me over real UDP: pymavlink streams FOLLOW_TARGET (as MAVSDK's follow_me plugin
does) and the vehicle in PX4's AUTO.FOLLOW_TARGET keeps FLW_TGT_DST from it at FLW_TGT_FA
(here 90 deg: to the right of a north-going target), FLW_TGT_HT above home."""

from __future__ import annotations

import math

import pytest

from protocol.geodesy import GeoOrigin
from protocol.mavlink import mavlink
from protocol.px4 import DEFAULT_ORIGIN, AutoSubMode, FlightMode, MainMode
from tests.mavclient import MavClient, SetpointStream, takeoff_and_hold

M = mavlink
SPEED = 4.0
INSTANCE = 36
SYSID = INSTANCE + 1
TARGET = (12.0, 3.0)  # local north, east (m): standing, heading north
pytestmark = pytest.mark.timeout(120)


def test_follow_me_holds_flw_tgt_dst_off_the_target(processes):
    params = {"FLW_TGT_DST": 6.0, "FLW_TGT_FA": 90.0, "FLW_TGT_HT": 9.0}
    processes.vehicle(INSTANCE, speed=SPEED, params=params)
    c = MavClient(14540 + INSTANCE, sysid=SYSID)
    lat, lon = GeoOrigin(*DEFAULT_ORIGIN).reproject(*TARGET)

    def report():
        return M.MAVLink_follow_target_message(
            0, 1, int(round(lat * 1e7)), int(round(lon * 1e7)), 488.0,
            [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0] * 3, [0.0] * 3, 0,
        )  # fmt: skip

    try:
        c.heartbeat()
        c.wait("HEARTBEAT", 15)
        takeoff_and_hold(c, 5.0)
        with SetpointStream(c, report, 5.0):
            assert c.set_mode(MainMode.AUTO, AutoSubMode.FOLLOW_TARGET) == 0
            hb = c.wait("HEARTBEAT", 5, lambda h: h.custom_mode == FlightMode.FOLLOW_ME)
            assert hb.base_mode & M.MAV_MODE_FLAG_AUTO_ENABLED
            want = (TARGET[0], TARGET[1] + 6.0, -9.0)  # course north, 90 deg: east of it

            def settled(m) -> bool:
                return math.dist((m.x, m.y, m.z), want) < 0.15 and math.hypot(m.vx, m.vy) < 0.1

            m = c.wait("LOCAL_POSITION_NED", 40, settled)
            t0 = m.time_boot_ms
            while m.time_boot_ms - t0 < 3000:  # and it stays there
                m = c.wait("LOCAL_POSITION_NED", 5)
                assert math.dist((m.x, m.y, m.z), want) < 0.3
            att = c.wait("ATTITUDE", 5)
            assert att.yaw == pytest.approx(-math.pi / 2, abs=0.1)  # facing the target (west)
    finally:
        c.close()
