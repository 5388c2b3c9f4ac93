"""The mission protocol over real UDP with pymavlink: upload, download, clear, and a
mission of four waypoints and RTL that flies and reports every item reached."""

from __future__ import annotations

import math

import pytest

from protocol.geodesy import GeoOrigin
from protocol.mavlink import mavlink
from protocol.px4 import DEFAULT_ORIGIN, AutoSubMode, FlightMode, MainMode
from tests.mavclient import MavClient

M = mavlink
SPEED = 4.0
INSTANCE = 28
SYSID = INSTANCE + 1
pytestmark = pytest.mark.timeout(120)
SQUARE = [(8.0, 0.0), (8.0, 8.0), (0.0, 8.0), (0.0, 0.0)]  # local north, east (m)
ALT = 4.0


def items(origin: GeoOrigin) -> list:
    out = []
    for seq, (n, e) in enumerate(SQUARE):
        lat, lon = origin.reproject(n, e)
        out.append(
            M.MAVLink_mission_item_int_message(
                SYSID, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                int(seq == 0), 1, 0.0, 0.5, 0.0, math.nan,
                int(round(lat * 1e7)), int(round(lon * 1e7)), ALT, 0,
            )
        )  # fmt: skip
    out.append(
        M.MAVLink_mission_item_int_message(
            SYSID, 1, 4, M.MAV_FRAME_MISSION, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 1,
            0, 0, 0, 0, 0, 0, 0, 0,
        )
    )  # fmt: skip
    return out


def upload(c: MavClient, plan: list) -> int:
    c.send(M.MAVLink_mission_count_message(SYSID, 1, len(plan), 0))
    while True:
        m = c.wait(("MISSION_REQUEST_INT", "MISSION_ACK"), 5)
        if m.get_type() == "MISSION_ACK":
            return m.type
        assert m.mission_type == 0
        c.send(plan[m.seq])


def test_upload_download_fly_and_clear(processes):
    processes.vehicle(INSTANCE, speed=SPEED, params={"RTL_RETURN_ALT": 6})
    c = MavClient(14540 + INSTANCE, sysid=SYSID)
    try:
        c.heartbeat()
        c.wait("HEARTBEAT", 15)
        # Home is the local origin here (no --home), so local NED = the origin's frame.
        origin = GeoOrigin(*DEFAULT_ORIGIN)
        plan = items(origin)
        assert upload(c, plan) == M.MAV_MISSION_ACCEPTED

        c.send(M.MAVLink_mission_request_list_message(SYSID, 1, 0))
        assert c.wait("MISSION_COUNT", 5).count == len(plan)
        for seq, sent in enumerate(plan):
            c.send(M.MAVLink_mission_request_int_message(SYSID, 1, seq, 0))
            got = c.wait("MISSION_ITEM_INT", 5, lambda m, s=seq: m.seq == s)
            assert (got.command, got.x, got.y, got.z) == (sent.command, sent.x, sent.y, sent.z)

        assert c.set_mode(MainMode.AUTO, AutoSubMode.MISSION) == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        reached, closest = [], [math.inf] * 4
        current = set()
        while len(reached) < len(plan):
            m = c.wait(("MISSION_ITEM_REACHED", "MISSION_CURRENT", "LOCAL_POSITION_NED"), 30)
            if m.get_type() == "MISSION_ITEM_REACHED":
                reached.append(m.seq)
            elif m.get_type() == "MISSION_CURRENT":
                current.add(m.seq)
                assert m.total == len(plan)
            else:
                for i, (n, e) in enumerate(SQUARE):
                    closest[i] = min(closest[i], math.dist((m.x, m.y, m.z), (n, e, -ALT)))
        assert reached == [0, 1, 2, 3, 4]
        assert current >= {0, 1, 2, 3}
        assert max(closest) < 0.6, closest
        hb = c.wait("HEARTBEAT", 5, lambda h: h.custom_mode == FlightMode.RTL)
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        state = c.wait("MISSION_CURRENT", 5)
        assert state.mission_state == M.MISSION_STATE_COMPLETE
        c.wait("HEARTBEAT", 60, lambda h: not h.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        home = c.wait("LOCAL_POSITION_NED", 5)
        assert math.hypot(home.x, home.y) < 0.5 and abs(home.z) < 0.1

        c.send(M.MAVLink_mission_clear_all_message(SYSID, 1, 0))
        assert c.wait("MISSION_ACK", 5).type == M.MAV_MISSION_ACCEPTED
        c.send(M.MAVLink_mission_request_list_message(SYSID, 1, 0))
        assert c.wait("MISSION_COUNT", 5).count == 0
        # A command PX4 would not fly: refused at upload, with the reason.
        bad = plan[:1]
        bad[0] = M.MAVLink_mission_item_int_message(
            SYSID, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 31000, 1, 1, 0, 0, 0, 0, 0, 0, 5, 0
        )
        assert upload(c, bad) == M.MAV_MISSION_UNSUPPORTED
    finally:
        c.close()
