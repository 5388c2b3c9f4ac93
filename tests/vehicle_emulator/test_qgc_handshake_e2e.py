"""QGroundControl's first seconds on a link, replayed with pymavlink on the GCS link.

The order and the fields follow QGroundControl's connection sequence for PX4
(InitialConnectStateMachine, ParameterManager, PlanManager, PX4FirmwarePlugin):
heartbeat as sysid 255, autopilot version, protocol version, the full parameter
list, mission/fence/rally lists, home position, message intervals, then arm,
PX4 mode changes and a takeoff from its UI with NaN for what it leaves to the vehicle.
"""

from __future__ import annotations

import math
import struct
import time

import pytest
from pymavlink.generator.mavcrc import x25crc

from protocol.mavlink import mavlink
from protocol.px4 import DEFAULT_ORIGIN, AutoSubMode, FlightMode, MainMode
from tests.mavclient import MavClient
from vehicle_emulator.params import INT32, SPECS
from vehicle_emulator.telemetry import MAVLINK_MSG_ID_PROTOCOL_VERSION, PROTOCOL_VERSION_CRC_EXTRA

M = mavlink
SPEED = 4.0
INSTANCE = 5
SYSID = INSTANCE + 1
QGC_SYSID, QGC_COMPID = 255, M.MAV_COMP_ID_MISSIONPLANNER
pytestmark = pytest.mark.timeout(90)

# What QGroundControl's PX4 plugin reads on connect, with PX4's defaults.
QGC_PARAMS = {
    "SYS_AUTOSTART": 10040,  # SIH quadrotor X airframe
    "NAV_RCL_ACT": 2,
    "NAV_DLL_ACT": 0,
    "COM_LOW_BAT_ACT": 0,
    "GF_ACTION": 2,
    "COM_DL_LOSS_T": 10,
    "COM_RC_LOSS_T": 0.5,
    "RTL_RETURN_ALT": 60.0,
    "RTL_DESCEND_ALT": 30.0,
    "RTL_LAND_DELAY": 0.0,
    "GF_MAX_HOR_DIST": 0.0,
    "GF_MAX_VER_DIST": 0.0,
    "COM_OBL_RC_ACT": 0,
    "COM_OF_LOSS_T": 1.0,
    "MIS_TAKEOFF_ALT": 2.5,
    "MPC_XY_VEL_MAX": 12.0,
    "COM_RC_IN_MODE": 3,
    "BAT1_N_CELLS": 4,
    "BAT_LOW_THR": 0.15,
    "BAT_CRIT_THR": 0.07,
    "BAT_EMERGEN_THR": 0.05,
    "MAV_SYS_ID": SYSID,
}


def _value(pv) -> float:
    if pv.param_type == M.MAV_PARAM_TYPE_INT32:  # PX4: the int's bytes in the float field
        return struct.unpack("<i", struct.pack("<f", pv.param_value))[0]
    return pv.param_value


def test_qgroundcontrol_connect_sequence(processes):
    processes.vehicle(INSTANCE, speed=SPEED)
    c = MavClient(14550, sysid=SYSID, source_system=QGC_SYSID, source_component=QGC_COMPID)
    try:
        _handshake(c)
    finally:
        c.close()


def _unknown_frame(c: MavClient, msg_id: int, timeout: float) -> bytes:
    """The raw frame of a message pymavlink's dialect does not know (it keeps no header)."""
    deadline = time.monotonic() + timeout
    while (left := deadline - time.monotonic()) > 0:
        m = c.recv(left)
        if m is not None and m.get_type() == f"UNKNOWN_{msg_id}":
            return bytes(m.data)
    raise TimeoutError(f"no message {msg_id} within {timeout} s")


def _ack(c: MavClient, command: int, *params: float) -> int:
    """COMMAND_LONG as QGC sends it (unused params 0, target the autopilot)."""
    return c.command(command, *params)


def _handshake(c: MavClient) -> None:
    c.heartbeat()
    hb = c.wait("HEARTBEAT", 15)
    assert (hb.type, hb.autopilot) == (M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4)
    c.heartbeat()

    # Autopilot version, both ways QGC asks for it.
    assert _ack(c, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    av = c.wait("AUTOPILOT_VERSION", 5)
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert av.flight_sw_version >> 24 == 1
    assert _ack(c, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1) == 0
    assert c.wait("AUTOPILOT_VERSION", 5).uid == av.uid

    # PROTOCOL_VERSION (300): not in pymavlink's common dialect, so it arrives as an
    # unknown message; decode the payload (MAVLink 2 trims trailing zeros).
    assert _ack(c, M.MAV_CMD_REQUEST_MESSAGE, MAVLINK_MSG_ID_PROTOCOL_VERSION) == 0
    frame = _unknown_frame(c, MAVLINK_MSG_ID_PROTOCOL_VERSION, 5.0)
    assert frame[0] == M.PROTOCOL_MARKER_V2 and frame[5] == SYSID  # MAVLink 2, from the vehicle
    payload = frame[10 : 10 + frame[1]]
    crc = x25crc(frame[1 : 10 + frame[1]])
    crc.accumulate(bytes([PROTOCOL_VERSION_CRC_EXTRA]))  # what a dialect with it checks
    assert struct.unpack("<H", frame[10 + frame[1] : 12 + frame[1]])[0] == crc.crc
    version, vmin, vmax, spec, lib = struct.unpack("<HHH8s8s", payload.ljust(22, b"\0"))
    assert (version, vmin, vmax) == (200, 100, 200)
    assert spec == bytes(8) and lib != bytes(8)

    # The full parameter list: count and index consistent, no gaps, PX4 types and defaults.
    c.send(M.MAVLink_param_request_list_message(SYSID, 1))
    first = c.wait("PARAM_VALUE", 5)
    count = first.param_count
    got = {first.param_index: first}
    while len(got) < count:
        pv = c.wait("PARAM_VALUE", 5)
        assert pv.param_count == count
        got[pv.param_index] = pv
    assert sorted(got) == list(range(count))
    assert count == len(SPECS)
    by_name = {pv.param_id: pv for pv in got.values()}
    assert len(by_name) == count
    for spec in SPECS:
        pv = by_name[spec.name]
        assert pv.param_type == spec.type, spec.name
        if spec.type == INT32:
            assert _value(pv) == int(spec.default) or spec.name == "MAV_SYS_ID", spec.name
    for name, default in QGC_PARAMS.items():
        assert _value(by_name[name]) == pytest.approx(default), name
    assert by_name["SYS_AUTOSTART"].param_type == M.MAV_PARAM_TYPE_INT32

    # Mission, fence and rally: empty, each answered with its own mission_type.
    for mission_type in (
        M.MAV_MISSION_TYPE_MISSION,
        M.MAV_MISSION_TYPE_FENCE,
        M.MAV_MISSION_TYPE_RALLY,
    ):
        c.send(M.MAVLink_mission_request_list_message(SYSID, 1, mission_type))
        mc = c.wait("MISSION_COUNT", 5, lambda m, t=mission_type: m.mission_type == t)
        assert mc.count == 0
        assert (mc.target_system, mc.target_component) == (QGC_SYSID, QGC_COMPID)

    # Home position on request.
    assert _ack(c, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION) == 0
    home = c.wait("HOME_POSITION", 5)
    assert home.altitude == pytest.approx(DEFAULT_ORIGIN[2] * 1000, abs=1000)

    # Message intervals: a stream QGC wants faster, and the fixed heartbeat.
    assert _ack(c, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD, 100_000) == 0
    assert _ack(c, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, 100_000) == (
        M.MAV_RESULT_FAILED
    )
    assert _ack(c, M.MAV_CMD_SET_MESSAGE_INTERVAL, MAVLINK_MSG_ID_PROTOCOL_VERSION, 1e6) == (
        M.MAV_RESULT_DENIED
    )

    # Flying from QGC's UI: mode Hold, arm, takeoff with NaN fields, Land.
    custom = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert _ack(c, M.MAV_CMD_DO_SET_MODE, custom, MainMode.AUTO, AutoSubMode.LOITER) == 0
    assert _ack(c, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    c.wait("HEARTBEAT", 5, lambda h: h.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    nan = math.nan
    takeoff_amsl = home.altitude / 1000 + 4.0
    assert _ack(c, M.MAV_CMD_NAV_TAKEOFF, -1, 0, 0, nan, nan, nan, takeoff_amsl) == 0
    c.wait("HEARTBEAT", 5, lambda h: h.custom_mode == FlightMode.TAKEOFF)
    c.wait("HEARTBEAT", 20, lambda h: h.custom_mode == FlightMode.HOLD)
    pos = c.wait("GLOBAL_POSITION_INT", 5)
    assert pos.relative_alt / 1000 == pytest.approx(4.0, abs=0.3)
    armed = custom | M.MAV_MODE_FLAG_SAFETY_ARMED
    assert _ack(c, M.MAV_CMD_DO_SET_MODE, armed, MainMode.AUTO, AutoSubMode.LAND) == 0
    c.wait("HEARTBEAT", 5, lambda h: h.custom_mode == FlightMode.LAND)
    c.wait("EXTENDED_SYS_STATE", 30, lambda s: s.landed_state == M.MAV_LANDED_STATE_ON_GROUND)
    c.wait("HEARTBEAT", 10, lambda h: not h.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
