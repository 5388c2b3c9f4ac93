"""In-process checks of PX4 behaviour added for issue 11: failure injection, orbit,
joystick (MANUAL_CONTROL) modes, geofence and HIGHRES_IMU."""

from __future__ import annotations

import math

import pytest

from protocol.constants import STANDARD_GRAVITY as GRAVITY
from protocol.mavlink import mavlink
from protocol.px4 import FlightMode, MainMode
from vehicle_emulator.commander import ACCEPTED, DENIED, TEMPORARILY_REJECTED, UNSUPPORTED
from vehicle_emulator.dynamics import STEP_S
from vehicle_emulator.geofence import Polygon
from vehicle_emulator.manual import expo_deadzone
from vehicle_emulator.mission import MissionProtocol
from vehicle_emulator.params import ParamStore
from vehicle_emulator.vehicle import VehicleModel

M = mavlink
NAN = math.nan


def hover(params: dict[str, float] | None = None, altitude: float = 5.0) -> VehicleModel:
    p = ParamStore()
    p.set("MIS_TAKEOFF_ALT", altitude)
    for k, val in (params or {}).items():
        p.set(k, val)
    v = VehicleModel(p)
    assert v.commander.arm(v.state, v.now) == ACCEPTED
    assert v.commander.takeoff(v.state, v.now, NAN, 0.0) == ACCEPTED
    run(v, 8.0)
    assert v.commander.mode == FlightMode.HOLD
    assert -v.state.position[2] == pytest.approx(altitude, abs=0.1)
    return v


def run(v: VehicleModel, seconds: float, each=None) -> None:
    for i in range(int(round(seconds / STEP_S))):
        if each is not None:
            each(i)
        v.step()


def texts(v: VehicleModel) -> list[str]:
    return [t for _, t in v.commander.take_events()]


# ---- failure injection -------------------------------------------------------------
def test_failure_injection_is_denied_unless_sys_failure_en():
    v = hover()
    v.commander.take_events()
    c = v.commander
    assert c.inject_failure(M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF, 1, v.now) == DENIED
    assert "Failure injection disabled" in texts(v)
    assert not c.failures.motors_off
    v.set_param("SYS_FAILURE_EN", 1)
    assert c.inject_failure(M.FAILURE_UNIT_SENSOR_GYRO, M.FAILURE_TYPE_OFF, 0, v.now) == UNSUPPORTED
    assert c.inject_failure(M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_STUCK, 1, v.now) == (
        UNSUPPORTED
    )


def test_motor_off_crashes_the_vehicle():
    v = hover({"SYS_FAILURE_EN": 1})
    c = v.commander
    c.take_events()
    assert c.inject_failure(M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF, 1, v.now) == ACCEPTED
    peak_speed = 0.0
    for _ in range(int(6.0 / STEP_S)):
        v.step()
        peak_speed = max(peak_speed, v.state.velocity[2])
    said = texts(v)
    assert "Failure injected: motor 1 off" in said
    assert "Critical failure detected: attitude" in said
    assert any(t.startswith("Crash: ground impact") for t in said), said
    assert v.state.position[2] == pytest.approx(0.0, abs=0.01)
    assert peak_speed > 3.0  # fell, not landed
    assert not c.armed and c.terminated and c.landed


def test_gps_off_descends_after_ekf2_noaid_tout():
    v = hover({"SYS_FAILURE_EN": 1})
    c = v.commander
    t0 = v.now
    assert c.inject_failure(M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF, 0, v.now) == ACCEPTED
    run(v, 4.9)
    assert c.mode == FlightMode.HOLD and c.position_valid  # dead reckoning still
    while c.position_valid:
        v.step()
    assert v.now - t0 == pytest.approx(5.0, abs=0.01)
    assert c.mode == FlightMode.LAND and c.failsafe
    assert "Failsafe activated: no position, Descend" in texts(v)
    assert c.set_mode(MainMode.AUTO, 3, v.state, v.now) == TEMPORARILY_REJECTED  # no Hold
    run(v, 12.0)
    assert c.landed and not c.armed  # descended at MPC_LAND_SPEED and disarmed
    assert c.inject_failure(M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OK, 0, v.now) == ACCEPTED
    run(v, 0.1)
    assert c.position_valid


# ---- orbit ----------------------------------------------------------------------
@pytest.mark.parametrize("radius, speed", [(5.0, 2.0), (-3.0, 1.5)])
def test_orbit_circles_at_its_radius_and_speed(radius, speed):
    v = hover()
    c = v.commander
    cx, cy = 2.0, -1.0
    assert c.do_orbit(v.state, v.now, (radius, speed, NAN, 0, NAN, NAN, NAN), (cx, cy), -6.0) == (
        ACCEPTED
    )
    assert c.mode == FlightMode.ORBIT
    run(v, 15.0)  # get onto the circle
    radii, angles = [], []
    for _ in range(int(20.0 / STEP_S)):
        v.step()
        x, y, z = v.state.position
        radii.append(math.hypot(x - cx, y - cy))
        angles.append(math.atan2(y - cy, x - cx))
    unwrapped = [angles[0]]
    for a in angles[1:]:
        unwrapped.append(unwrapped[-1] + math.remainder(a - unwrapped[-1], 2 * math.pi))
    omega = (unwrapped[-1] - unwrapped[0]) / 20.0
    assert sum(radii) / len(radii) == pytest.approx(abs(radius), abs=0.2)
    # Positive radius: clockwise from above (north -> east), i.e. the NED angle grows.
    assert omega == pytest.approx(math.copysign(speed / abs(radius), radius), rel=0.1)
    assert -v.state.position[2] == pytest.approx(6.0, abs=0.2)


def test_orbit_is_refused_on_the_ground():
    v = VehicleModel()
    assert v.commander.do_orbit(v.state, v.now, (5, 1, NAN, 0, NAN, NAN, NAN), None, NAN) == (
        TEMPORARILY_REJECTED
    )


# ---- joystick ---------------------------------------------------------------------
def test_position_mode_needs_a_joystick_and_flies_with_it():
    v = hover()
    c = v.commander
    assert c.set_mode(MainMode.POSCTL, 0, v.state, v.now) == TEMPORARILY_REJECTED
    stick = {"x": 0, "z": 500}
    c.manual_input(v.now, 0, 0, 500, 0)
    assert c.set_mode(MainMode.POSCTL, 0, v.state, v.now) == ACCEPTED
    start = v.state.position

    def joystick(i: int) -> None:
        if i % 12 == 0:  # ~20 Hz
            c.manual_input(v.now, stick["x"], 0, stick["z"], 0)

    run(v, 3.0, joystick)  # centred sticks hold
    assert math.dist(v.state.position, start) < 0.3
    stick["x"] = 500
    run(v, 8.0, joystick)
    # Half stick: deadzone 0.1 and expo 0.6 make it 0.23 of MPC_VEL_MANUAL, 2.30 m/s. The
    # velocity integrator works against SIH's drag (1 N s/m) as slowly as in PX4's SIH.
    expected = expo_deadzone(0.5, 0.6, 0.1) * 10.0
    assert expected == pytest.approx(2.30, abs=0.01)
    assert v.state.velocity[0] == pytest.approx(expected, rel=0.12)
    assert abs(v.state.velocity[1]) < 0.1
    stick["x"] = 0
    run(v, 4.0, joystick)
    held = v.state.position
    run(v, 3.0, joystick)
    assert math.dist(v.state.position, held) < 0.3
    stick["z"] = 1000  # full throttle stick: climb at MPC_Z_VEL_MAX_UP
    run(v, 3.0, joystick)
    assert -v.state.velocity[2] == pytest.approx(3.0, rel=0.1)
    # The joystick stops: after COM_RC_LOSS_T, NAV_RCL_ACT (2: Return).
    c.take_events()
    run(v, 0.6)
    assert c.mode == FlightMode.RTL and c.failsafe
    assert "Failsafe activated: manual control lost, Return" in texts(v)


def test_altitude_and_stabilized_modes_follow_the_sticks():
    v = hover()
    c = v.commander
    c.manual_input(v.now, 0, 0, 500, 0)
    assert c.set_mode(MainMode.ALTCTL, 0, v.state, v.now) == ACCEPTED
    z0 = v.state.position[2]
    run(v, 3.0, lambda i: i % 12 or c.manual_input(v.now, 0, 300, 500, 0))
    assert v.state.velocity[1] > 1.0  # rolled right: drifting east
    assert v.state.position[2] == pytest.approx(z0, abs=0.3)  # centred throttle holds
    assert c.set_mode(MainMode.STABILIZED, 0, v.state, v.now) == ACCEPTED
    run(v, 1.0, lambda i: i % 12 or c.manual_input(v.now, 0, 0, 500, 0))
    roll, pitch, _ = (abs(a) for a in __import__("protocol.frames").frames.euler_from_quat(
        v.state.attitude
    ))  # fmt: skip
    assert roll < math.radians(3) and pitch < math.radians(3)


# ---- geofence ---------------------------------------------------------------------
def test_max_horizontal_distance_breach_holds():
    v = hover({"GF_MAX_HOR_DIST": 10.0, "GF_ACTION": 2})
    c = v.commander
    from vehicle_emulator.control import TrajectorySetpoint

    v.offboard_setpoint(TrajectorySetpoint(velocity=(4.0, 0.0, 0.0)))
    assert c.set_mode(MainMode.OFFBOARD, 0, v.state, v.now) == ACCEPTED
    c.take_events()
    run(v, 6.0, lambda i: i % 25 or v.offboard_setpoint(TrajectorySetpoint(velocity=(4, 0, 0))))
    assert c.mode == FlightMode.HOLD
    assert "Geofence: too far from home, Hold" in texts(v)
    assert v.state.position[0] < 10.5


def test_uploaded_exclusion_polygon_triggers_gf_action_land():
    v = hover({"GF_ACTION": 5})
    c = v.commander
    proto = MissionProtocol(lambda lat, lon: (lat, lon), 488.0, c.mission, fence=c.geofence)
    square = [(6.0, -3.0), (6.0, 3.0), (12.0, 3.0), (12.0, -3.0)]
    gcs = (255, 190)
    proto.on_count(gcs, 4, M.MAV_MISSION_TYPE_FENCE)
    for seq, (n, e) in enumerate(square):
        item = M.MAVLink_mission_item_int_message(
            1, 1, seq, M.MAV_FRAME_GLOBAL_INT, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
            0, 1, 4, 0, 0, 0, int(n * 1e7), int(e * 1e7), 0, M.MAV_MISSION_TYPE_FENCE,
        )  # fmt: skip
        [reply] = proto.on_item(gcs, item, True)
    assert reply.get_type() == "MISSION_ACK" and reply.type == M.MAV_MISSION_ACCEPTED
    assert c.geofence.zones == [Polygon(tuple(square), False)]
    [count] = proto.on_request_list(gcs, M.MAV_MISSION_TYPE_FENCE)
    assert count.count == 4
    assert c.reposition(v.state, v.now, (20.0, 0.0, -5.0), NAN) == ACCEPTED
    c.take_events()
    run(v, 8.0)
    assert c.mode == FlightMode.LAND
    assert "Geofence: inside exclusion zone, Land" in texts(v)
    assert v.state.position[0] < 12.0


# ---- streams ----------------------------------------------------------------------
def test_highres_imu_measures_gravity_in_hover():
    from protocol.geodesy import GeoOrigin
    from protocol.px4 import DEFAULT_ORIGIN
    from vehicle_emulator.telemetry import ONBOARD_RATES, TelemetryBuilder

    v = hover()
    tm = TelemetryBuilder(v, 1, GeoOrigin(*DEFAULT_ORIGIN), (0.0, 0.0))
    m = tm.build(M.MAVLINK_MSG_ID_HIGHRES_IMU)
    assert ONBOARD_RATES[M.MAVLINK_MSG_ID_HIGHRES_IMU] == 50.0
    assert m.zacc == pytest.approx(-GRAVITY, abs=0.2)
    assert abs(m.xacc) < 0.2 and abs(m.yacc) < 0.2
    assert m.pressure_alt == pytest.approx(493.0, abs=0.1)
    assert m.abs_pressure == pytest.approx(955.0, abs=2.0)
    assert math.hypot(m.xmag, m.ymag, m.zmag) == pytest.approx(0.48, abs=0.02)


def test_do_set_mode_with_base_mode_flags_only_as_px4():
    # MAVProxy's numeric "mode 4" sends DO_SET_MODE(4, 0, 0): PX4 reads AUTO -> Mission.
    v = hover()
    c = v.commander
    assert c.set_base_mode(M.MAV_MODE_FLAG_AUTO_ENABLED, v.state, v.now) == TEMPORARILY_REJECTED
    assert "Mission rejected: no mission" in texts(v)  # armed, no mission: as PX4
    manual_guided = M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED
    c.manual_input(v.now, 0, 0, 500, 0)
    assert c.set_base_mode(manual_guided, v.state, v.now) == ACCEPTED
    assert c.mode == FlightMode.POSCTL
    assert c.set_base_mode(0, v.state, v.now) == DENIED


# ---- follow me ---------------------------------------------------------------------
def test_follow_me_keeps_flw_tgt_dst_behind_a_moving_target_at_flw_tgt_ht():
    v = hover(altitude=8.0)
    c = v.commander
    assert c.set_mode(MainMode.AUTO, 8, v.state, v.now) == ACCEPTED
    assert c.mode == FlightMode.FOLLOW_ME
    t0 = v.now

    def target(i: int) -> None:
        if i % 50 == 0:  # 5 Hz, walking east at 2 m/s from 4 m north of home
            t = v.now - t0
            c.follow.receive(v.now, (4.0, 2.0 * t, 0.0), (0.0, 2.0, 0.0), v.params)

    run(v, 25.0, target)
    tx, ty = 4.0, 2.0 * (v.now - t0)
    x, y, z = v.state.position
    assert math.hypot(x - tx, y - ty) == pytest.approx(8.0, abs=0.5)  # FLW_TGT_DST
    assert ty - y == pytest.approx(8.0, abs=0.5) and abs(x - tx) < 0.5  # behind (FA 180)
    assert -z == pytest.approx(8.0, abs=0.3)  # FLW_TGT_HT above home
    assert v.state.velocity[1] == pytest.approx(2.0, abs=0.2)
    yaw = __import__("protocol.frames").frames.yaw_from_quat(v.state.attitude)
    assert yaw == pytest.approx(math.pi / 2, abs=0.1)  # facing the target
    # The target falls silent: PX4 holds.
    run(v, 3.0)
    held = v.state.position
    run(v, 2.0)
    assert math.dist(held, v.state.position) < 0.3
