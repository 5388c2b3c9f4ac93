"""AUTO.MISSION on the pure vehicle model, and the mission protocol's vehicle side."""

from __future__ import annotations

import math

import pytest

from protocol.mavlink import mavlink
from protocol.px4 import AutoSubMode, FlightMode, MainMode
from vehicle_emulator.commander import ACCEPTED, TEMPORARILY_REJECTED
from vehicle_emulator.mission import MissionProtocol, NavItem
from vehicle_emulator.vehicle import VehicleModel

M = mavlink
NAN = math.nan
SQUARE = [(12.0, 0.0), (12.0, 12.0), (0.0, 12.0), (0.0, 0.0)]


def wp(seq, x, y, alt, accept=0.5):
    return NavItem(seq, M.MAV_CMD_NAV_WAYPOINT, x, y, alt, True, (0.0, accept, 0.0, NAN))


def square_then_rtl() -> list[NavItem]:
    items = [wp(0, *SQUARE[0], 4.0)]
    items.append(NavItem(1, M.MAV_CMD_DO_CHANGE_SPEED, NAN, NAN, NAN, True, (1, 3.0, -1, 0)))
    items += [wp(i + 2, *xy, 4.0) for i, xy in enumerate(SQUARE[1:])]
    items.append(NavItem(5, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN, NAN, NAN, True, (0,) * 4))
    return items


def mission_mode(v: VehicleModel) -> int:
    return v.commander.set_mode(MainMode.AUTO, AutoSubMode.MISSION, v.state, v.now)


def test_mission_needs_a_mission_once_armed():
    v = VehicleModel()
    assert mission_mode(v) == ACCEPTED  # disarmed: PX4 keeps the intent
    assert v.commander.arm(v.state, v.now) == TEMPORARILY_REJECTED
    assert any("no valid mission" in t for _, t in v.commander.take_events())


def test_four_waypoints_and_rtl_fly_and_each_item_is_reached():
    v = VehicleModel()
    v.set_param("RTL_RETURN_ALT", 5.0)
    v.commander.mission.load(square_then_rtl())
    assert mission_mode(v) == ACCEPTED
    assert v.commander.arm(v.state, v.now) == ACCEPTED
    reached, closest, speeds, first_leg = [], {}, [], []
    modes = set()
    while v.commander.armed and v.now < 120.0:
        v.step()
        modes.add(v.commander.mode)
        p = v.state.position
        for i, (x, y) in enumerate(SQUARE):
            d = math.dist(p, (x, y, -4.0))
            closest[i] = min(closest.get(i, math.inf), d)
        if v.commander.mode == FlightMode.MISSION:
            ground_speed = math.hypot(*v.state.velocity[:2])
            (speeds if v.commander.mission.speed == 3.0 else first_leg).append(ground_speed)
        reached += [seq for kind, seq in v.commander.mission.take_events() if kind == "reached"]
    assert reached == [0, 1, 2, 3, 4, 5]  # every item, in order, RTL as it starts
    assert all(closest[i] < 0.6 for i in range(4)), closest
    # First leg at MPC_XY_CRUISE (5 m/s; 12 m is too short to reach it), then DO_CHANGE_SPEED
    # 3 m/s: the vehicle trails the trajectory and catches up, hence up to 0.4 above.
    assert 3.6 < max(first_leg) < 5.0
    assert 2.9 < max(speeds) < 3.45
    assert FlightMode.RTL in modes
    assert not v.commander.armed  # RTL landed at home and auto-disarmed
    assert math.hypot(*v.state.position[:2]) < 0.3


def test_land_item_lands_there_and_disarms():
    v = VehicleModel()
    items = [
        NavItem(0, M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, 3.0, True, (0,) * 4),
        NavItem(1, M.MAV_CMD_NAV_LAND, 4.0, -2.0, NAN, True, (0,) * 4),
    ]
    v.commander.mission.load(items)
    v.set_param("NAV_ACC_RAD", 0.5)
    assert v.commander.arm(v.state, v.now) == ACCEPTED
    assert mission_mode(v) == ACCEPTED
    peak, reached = 0.0, []
    while v.commander.armed and v.now < 40.0:
        v.step()
        peak = max(peak, -v.state.position[2])
        reached += [s for k, s in v.commander.mission.take_events() if k == "reached"]
    assert reached == [0, 1]
    # PX4 counts a takeoff item reached within NAV_MC_ALT_RAD (0.8 m) of its altitude.
    assert 3.0 - 0.8 < peak < 3.1
    assert math.dist(v.state.position[:2], (4.0, -2.0)) < 0.6
    assert v.state.position[2] == 0.0


def test_upload_download_clear_over_the_protocol():
    v = VehicleModel()
    proto = MissionProtocol(lambda lat, lon: (lat * 1e5, lon * 1e5), 488.0, v.commander.mission)
    gcs = (255, 190)
    [req] = proto.on_count(gcs, 2, 0)
    assert (req.get_type(), req.seq) == ("MISSION_REQUEST_INT", 0)
    item = M.MAVLink_mission_item_int_message(
        1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 16, 0, 1, 0, 0.5, 0, NAN, 100, 200, 4.0, 0
    )
    [req] = proto.on_item(gcs, item, True)
    assert req.seq == 1
    [req] = proto.on_item(gcs, item, True)  # a duplicate of 0: ask for 1 again
    assert req.seq == 1
    item.seq, item.command = 1, 12345
    [ack] = proto.on_item(gcs, item, True)
    assert (ack.get_type(), ack.type) == ("MISSION_ACK", M.MAV_MISSION_UNSUPPORTED)
    assert proto.items == []
    # Again, properly.
    proto.on_count(gcs, 2, 0)
    item.seq, item.command = 0, 16
    proto.on_item(gcs, item, True)
    item.seq, item.command, item.x = 1, 21, 300
    [ack] = proto.on_item(gcs, item, True)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    plan = v.commander.mission.plan
    assert [(it.command, it.x, it.y, it.z) for it in plan] == [
        (16, pytest.approx(1.0), pytest.approx(2.0), 4.0),
        (21, pytest.approx(3.0), pytest.approx(2.0), 4.0),
    ]
    [count] = proto.on_request_list(gcs, 0)
    assert count.count == 2
    [back] = proto.on_request(gcs, 1, 0, True)
    assert (back.seq, back.command, back.x, back.y, back.z) == (1, 21, 300, 200, 4.0)
    [bad] = proto.on_request(gcs, 2, 0, True)
    assert bad.type == M.MAV_MISSION_INVALID_SEQUENCE
    # Fence and rally uploads are taken too (tests/vehicle_emulator/test_geofence.py).
    [req] = proto.on_count(gcs, 3, M.MAV_MISSION_TYPE_FENCE)
    assert (req.get_type(), req.seq, req.mission_type) == ("MISSION_REQUEST_INT", 0, 1)
    assert proto.on_count(gcs, 0, M.MAV_MISSION_TYPE_RALLY)[0].type == M.MAV_MISSION_ACCEPTED
    [ack] = proto.on_clear(gcs, 0)
    assert (
        ack.type == M.MAV_MISSION_ACCEPTED and proto.items == [] and not v.commander.mission.valid
    )
