"""A geofence uploaded over the mission protocol (MAV_MISSION_TYPE_FENCE) with pymavlink,
downloaded back, and its breach answered with GF_ACTION as PX4 does (here 3: Return)."""

from __future__ import annotations

import math

import pytest

from protocol.geodesy import GeoOrigin
from protocol.mavlink import mavlink
from protocol.px4 import DEFAULT_ORIGIN, FlightMode
from tests.mavclient import MavClient, takeoff_and_hold

M = mavlink
SPEED = 4.0
INSTANCE = 34
SYSID = INSTANCE + 1
FENCE = M.MAV_MISSION_TYPE_FENCE
pytestmark = pytest.mark.timeout(120)


def fence_items(origin: GeoOrigin) -> list:
    """An inclusion circle of 10 m round home and an exclusion square 4..8 m east."""

    def item(seq, command, p1, n, e):
        lat, lon = origin.reproject(n, e)
        return M.MAVLink_mission_item_int_message(
            SYSID, 1, seq, M.MAV_FRAME_GLOBAL, command, 0, 1, p1, 0, 0, 0,
            int(round(lat * 1e7)), int(round(lon * 1e7)), 0, FENCE,
        )  # fmt: skip

    square = [(-2.0, 4.0), (2.0, 4.0), (2.0, 8.0), (-2.0, 8.0)]
    out = [item(0, M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 10.0, 0.0, 0.0)]
    for i, (n, e) in enumerate(square):
        out.append(item(1 + i, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 4, n, e))
    return out


def upload(c: MavClient, plan: list, mission_type: int) -> int:
    c.send(M.MAVLink_mission_count_message(SYSID, 1, len(plan), mission_type))
    while True:
        m = c.wait(("MISSION_REQUEST_INT", "MISSION_ACK"), 5)
        if m.get_type() == "MISSION_ACK":
            return m.type
        assert m.mission_type == mission_type
        c.send(plan[m.seq])


def test_fence_upload_download_and_a_breach_returns(processes):
    processes.vehicle(INSTANCE, speed=SPEED, params={"GF_ACTION": 3, "RTL_RETURN_ALT": 5})
    c = MavClient(14540 + INSTANCE, sysid=SYSID)
    try:
        c.heartbeat()
        c.wait("HEARTBEAT", 15)
        origin = GeoOrigin(*DEFAULT_ORIGIN)
        plan = fence_items(origin)
        assert upload(c, plan, FENCE) == M.MAV_MISSION_ACCEPTED
        c.send(M.MAVLink_mission_request_list_message(SYSID, 1, FENCE))
        assert c.wait("MISSION_COUNT", 5).count == len(plan)
        for seq, sent in enumerate(plan):
            c.send(M.MAVLink_mission_request_int_message(SYSID, 1, seq, FENCE))
            got = c.wait("MISSION_ITEM_INT", 5, lambda m, s=seq: m.seq == s)
            assert (got.command, got.param1, got.x, got.y, got.mission_type) == (
                sent.command, sent.param1, sent.x, sent.y, FENCE,
            )  # fmt: skip
        # A polygon of two vertices is no polygon: refused as PX4 refuses it.
        bad = [plan[1], plan[2]]
        bad = [
            M.MAVLink_mission_item_int_message(
                SYSID, 1, i, b.frame, b.command, 0, 1, 2, 0, 0, 0, b.x, b.y, 0, FENCE
            )
            for i, b in enumerate(bad)
        ]  # fmt: skip
        assert upload(c, bad, FENCE) == M.MAV_MISSION_INVALID_PARAM1
        assert upload(c, plan, FENCE) == M.MAV_MISSION_ACCEPTED

        takeoff_and_hold(c, 4.0)
        # Go 20 m north: out of the 10 m circle. PX4 predicts the stop point (GF_PREDICT).
        lat, lon = origin.reproject(20.0, 0.0)
        nan = math.nan
        assert c.command(M.MAV_CMD_DO_REPOSITION, -1, 1, 0, nan, lat, lon, 492.0) == 0
        text = c.wait("STATUSTEXT", 30, lambda t: t.text.startswith("Geofence"))
        assert text.text == "Geofence: outside inclusion zone, Return"
        assert text.severity == M.MAV_SEVERITY_CRITICAL
        c.wait("HEARTBEAT", 5, lambda h: h.custom_mode == FlightMode.RTL)
        farthest = 0.0
        while True:
            m = c.wait(("LOCAL_POSITION_NED", "HEARTBEAT"), 60)
            if m.get_type() == "HEARTBEAT":
                if not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED:
                    break
                continue
            farthest = max(farthest, math.hypot(m.x, m.y))
        print(f"geofence: farthest {farthest:.2f} m from home for a 10 m circle")
        assert farthest < 11.0
        home = c.wait("LOCAL_POSITION_NED", 5)
        assert math.hypot(home.x, home.y) < 0.5 and abs(home.z) < 0.1
    finally:
        c.close()
