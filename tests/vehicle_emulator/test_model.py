"""The pure vehicle model: SIH physics and the PX4-like cascade, stepped in-process."""

from __future__ import annotations

import math

import pytest

from protocol.constants import STANDARD_GRAVITY as GRAVITY
from protocol.px4 import FlightMode, MainMode
from vehicle_emulator.commander import ACCEPTED, TEMPORARILY_REJECTED
from vehicle_emulator.control import TrajectorySetpoint, mix
from vehicle_emulator.dynamics import STEP_S, AirframeParams, QuadrotorModel
from vehicle_emulator.vehicle import VehicleModel


def fly_to_hover(v: VehicleModel, altitude: float = 2.5, settle_s: float = 8.0) -> None:
    assert v.commander.arm(v.state, v.now) == ACCEPTED
    assert v.commander.takeoff(v.state, v.now, math.nan, 0.0) == ACCEPTED
    for _ in range(int(settle_s / STEP_S)):
        v.step()
    assert v.commander.mode == FlightMode.HOLD
    assert abs(-v.state.position[2] - altitude) < 0.1


def run(v: VehicleModel, seconds: float, sp=None, every: int = 10) -> list:
    trace = []
    for i in range(int(round(seconds / STEP_S))):
        if sp is not None and i % every == 0:
            v.offboard_setpoint(sp)
        v.step()
        trace.append(v.state.position)
    return trace


def test_hover_throttle_matches_weight_over_four_rotors():
    v = VehicleModel()
    fly_to_hover(v)
    run(v, 5.0)
    expected = AirframeParams().mass * GRAVITY / (4 * AirframeParams().t_max)
    mean_motor = sum(v.state.motors) / 4
    assert mean_motor == pytest.approx(expected, rel=0.02)
    assert abs(v.state.velocity[2]) < 0.01


def test_free_fall_accelerates_at_g():
    body = QuadrotorModel(AirframeParams(kdv=0.0))
    body.state.position = (0.0, 0.0, -100.0)
    n = 250  # one second with motors off
    for _ in range(n):
        body.step((0.0, 0.0, 0.0, 0.0))
    assert body.state.velocity[2] == pytest.approx(GRAVITY * n * STEP_S, rel=1e-6)
    assert body.state.acceleration[2] == pytest.approx(GRAVITY, rel=1e-9)


def test_ground_holds_a_vehicle_with_low_thrust():
    body = QuadrotorModel()
    for _ in range(250):
        body.step((0.3, 0.3, 0.3, 0.3))
    assert body.state.position == (0.0, 0.0, 0.0)
    assert body.state.on_ground


def test_position_step_settles_within_bounds():
    v = VehicleModel()
    fly_to_hover(v)
    sp = TrajectorySetpoint((3.0, 0.0, -2.5), yaw=0.0)
    run(v, 1.5, sp)
    assert v.commander.set_mode(MainMode.OFFBOARD, 0, v.state, v.now) == ACCEPTED
    trace = run(v, 10.0, sp)
    peak = max(p[0] for p in trace)
    assert peak < 3.0 * 1.10, f"overshoot {peak - 3.0:.3f} m"
    final = trace[-1]
    assert math.dist(final, (3.0, 0.0, -2.5)) < 0.2


def test_one_setpoint_just_before_the_switch_is_enough():
    """MAVSDK's examples: set_position_ned once, then offboard.start() at once (PX4 accepts)."""
    v = VehicleModel()
    fly_to_hover(v)
    sp = TrajectorySetpoint((2.0, 1.0, -4.0), yaw=0.0)
    assert v.commander.set_mode(MainMode.OFFBOARD, 0, v.state, v.now) == TEMPORARILY_REJECTED
    v.offboard_setpoint(sp)
    assert v.commander.set_mode(MainMode.OFFBOARD, 0, v.state, v.now) == ACCEPTED
    trace = run(v, 8.0, sp, every=int(0.05 / STEP_S))  # MAVSDK then repeats it at 20 Hz
    assert math.dist(trace[-1], (2.0, 1.0, -4.0)) < 0.2


def test_setpoint_older_than_com_of_loss_t_is_no_signal():
    v = VehicleModel()
    v.set_param("COM_OF_LOSS_T", 0.5)
    fly_to_hover(v)
    v.offboard_setpoint(TrajectorySetpoint((0.0, 0.0, -2.5)))
    run(v, 0.6)
    assert v.commander.set_mode(MainMode.OFFBOARD, 0, v.state, v.now) == TEMPORARILY_REJECTED
    assert v.commander.mode == FlightMode.HOLD


def test_position_setpoint_needs_a_valid_local_position():
    v = VehicleModel()
    fly_to_hover(v)
    v.commander.position_valid = False
    v.offboard_setpoint(TrajectorySetpoint((0.0, 0.0, -2.5)))
    assert v.commander.set_mode(MainMode.OFFBOARD, 0, v.state, v.now) == TEMPORARILY_REJECTED
    v.offboard_setpoint(TrajectorySetpoint(velocity=(0.0, 0.0, 0.0)))  # needs velocity only
    assert v.commander.set_mode(MainMode.OFFBOARD, 0, v.state, v.now) == ACCEPTED


def test_offboard_chosen_while_disarmed_flies_once_armed():
    v = VehicleModel()
    # PX4 keeps the mode intent while disarmed, signal or not; arming checks the signal.
    assert v.commander.set_mode(MainMode.OFFBOARD, 0, v.state, v.now) == ACCEPTED
    assert v.commander.mode == FlightMode.OFFBOARD
    assert v.commander.arm(v.state, v.now) == TEMPORARILY_REJECTED
    sp = TrajectorySetpoint((0.0, 0.0, -3.0), yaw=0.0)
    v.offboard_setpoint(sp)
    assert v.commander.arm(v.state, v.now) == ACCEPTED
    assert v.commander.mode == FlightMode.OFFBOARD
    trace = run(v, 8.0, sp, every=int(0.05 / STEP_S))
    assert v.commander.mode == FlightMode.OFFBOARD
    assert -trace[-1][2] == pytest.approx(3.0, abs=0.1)


def test_land_then_auto_disarm_after_com_disarm_land():
    v = VehicleModel()
    fly_to_hover(v)
    assert v.commander.land(v.state, v.now) == ACCEPTED
    t = 0.0
    while v.commander.armed and t < 20.0:
        v.step()
        t += STEP_S
    assert not v.commander.armed
    assert v.state.position[2] == 0.0
    # 2.5 m at 0.7 m/s, land detection, then COM_DISARM_LAND = 2 s
    assert 2.5 / 0.7 + 2.0 < t < 2.5 / 0.7 + 4.0


def test_preflight_auto_disarm_without_takeoff():
    v = VehicleModel()
    assert v.commander.arm(v.state, v.now) == ACCEPTED
    run(v, 9.5)
    assert v.commander.armed
    run(v, 1.0)
    assert not v.commander.armed


def test_mixer_keeps_motors_in_range_and_prioritises_roll_pitch():
    out = mix((5.0, -5.0, 5.0), 0.9)
    assert all(0.0 <= u <= 1.0 for u in out.motors)
    hover = mix((0.0, 0.0, 0.0), 0.49)
    assert hover.motors == pytest.approx((0.49,) * 4)
    # Pure roll: motors 1,2 up, 0,3 down by 1/sqrt 2 of the torque
    roll = mix((0.1, 0.0, 0.0), 0.5)
    assert roll.motors[1] - roll.motors[0] == pytest.approx(2 * 0.1 / math.sqrt(2))


def test_rtl_returns_home_and_lands():
    v = VehicleModel()
    v.set_param("RTL_RETURN_ALT", 4.0)
    fly_to_hover(v)
    v.commander.reposition(v.state, v.now, (6.0, -4.0, -2.5), math.nan)
    run(v, 8.0)
    assert math.dist(v.state.position[:2], (6.0, -4.0)) < 0.3
    assert v.commander.return_to_launch(v.state, v.now) == ACCEPTED
    peak = 0.0
    for _ in range(int(40 / STEP_S)):
        v.step()
        peak = max(peak, -v.state.position[2])
        if not v.commander.armed:
            break
    assert not v.commander.armed
    assert math.hypot(*v.state.position[:2]) < 0.3
    assert peak == pytest.approx(4.0, abs=0.3)


def test_land_descends_fast_high_and_slow_near_the_ground():
    """PX4: MPC_Z_V_AUTO_DN above MPC_LAND_ALT1, MPC_LAND_SPEED below MPC_LAND_ALT2, linear
    in between."""
    v = VehicleModel()
    assert v.commander.arm(v.state, v.now) == ACCEPTED
    assert v.commander.takeoff(v.state, v.now, 15.0, 0.0) == ACCEPTED
    run(v, 16.0)
    assert -v.state.position[2] == pytest.approx(15.0, abs=0.1)
    assert v.commander.land(v.state, v.now) == ACCEPTED
    commanded: dict[float, float] = {}
    flown: dict[float, float] = {}
    marks = [12.0, 7.5, 6.0, 3.0, 1.0]
    while v.commander.armed and not v.commander.landed and v.now < 60.0:
        v.step()
        height = -v.state.position[2]
        if marks and height <= marks[0]:
            demand, _ = v.commander.demand(v.state)
            commanded[marks[0]] = demand.velocity[2]
            flown[marks.pop(0)] = v.state.velocity[2]
    assert commanded == pytest.approx(
        {12.0: 1.5, 7.5: 1.1, 6.0: 0.86, 3.0: 0.7, 1.0: 0.7}, abs=0.01
    )
    # The velocity loop follows within a tenth of a metre per second (it lags the ramp).
    assert flown == pytest.approx(commanded, abs=0.1)
    assert flown[3.0] == pytest.approx(0.7, abs=0.02)
