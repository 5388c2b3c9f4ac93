"""Cascade PI: step response on thrust-vector dynamics, anti-windup, limits, frames."""

import numpy as np
import pytest

from gcs.hunt.cascade_pi import (
    DEFAULT_GAINS,
    PIGains,
    PIState,
    ThrustLimits,
    cascade_pi,
    enu_accel_to_attitude_ned,
    limit_accel,
    position_control,
    quat_to_thrust_axis_enu,
)
from protocol.constants import STANDARD_GRAVITY as GRAVITY
from protocol.frames import yaw_enu_to_ned_array as yaw_enu_to_ned

LIM = ThrustLimits()
DT = 0.02


def _simulate(ref, seconds, hover_true=LIM.hover_thrust, gains=DEFAULT_GAINS, n=1, dt=DT):
    """Point mass driven by the commanded attitude and thrust (thrust-vector dynamics)."""
    ref = np.broadcast_to(np.asarray(ref, float), (n, 3))
    state, p, v = PIState.zeros(n), np.zeros((n, 3)), np.zeros((n, 3))
    errors = []
    for _ in range(round(seconds / dt)):
        att, state = position_control(state, p, v, ref, np.zeros((n, 3)), np.zeros((n, 3)),
                                      np.pi / 2, dt, gains)
        assert np.all(att.thrust >= LIM.thr_min) and np.all(att.thrust <= LIM.thr_max)
        np.testing.assert_allclose(np.linalg.norm(att.q, axis=-1), 1.0, atol=1e-12)
        f = att.thrust[:, None] / hover_true * GRAVITY * quat_to_thrust_axis_enu(att.q)
        v = v + (f - [0.0, 0.0, GRAVITY]) * dt
        p = p + v * dt
        errors.append(np.linalg.norm(p - ref, axis=1).max())
    return np.array(errors), state


def test_step_response_converges():
    errors, _ = _simulate([3.0, -2.0, 1.5], 20.0)
    assert errors[: round(1.0 / DT)].min() > 1.0  # it really started 3.9 m away
    assert errors[round(8.0 / DT):].max() < 0.2
    assert errors[-1] < 0.01


def test_integrator_removes_hover_thrust_mismatch():
    # the vehicle really needs 0.539 to hover (10 % more); the controller assumes 0.49
    g = DEFAULT_GAINS
    errors, state = _simulate([0.0, 0.0, 1.0], 80.0, hover_true=1.1 * LIM.hover_thrust, dt=0.05)
    assert errors[round(40.0 / 0.05):].max() < 0.2
    assert errors[-1] < 0.02
    # Kiv * integral supplies the missing (1.1 - 1) g = 0.98 m/s^2
    assert -g.kiv * state.integral[0, 2] == pytest.approx(0.1 * GRAVITY, rel=0.03)
    # without the integral term the error stays at 0.98 / (Kpx Kpv) = 1.09 m
    errors_p, _ = _simulate([0.0, 0.0, 1.0], 80.0, hover_true=1.1 * LIM.hover_thrust,
                            gains=PIGains(g.kpx, g.kpv, 0.0), dt=0.05)
    assert errors_p[-1] == pytest.approx(0.1 * GRAVITY / (g.kpx * g.kpv), rel=0.02)


def test_hover_at_zero_error_is_level_with_hover_thrust():
    att, state = position_control(PIState.zeros(), np.array([1.0, 2, 3]), np.zeros(3),
                                  np.array([1.0, 2, 3]), np.zeros(3), np.zeros(3), np.pi / 2, DT)
    np.testing.assert_allclose(att.q, [1.0, 0.0, 0.0, 0.0], atol=1e-15)
    assert att.thrust == pytest.approx(LIM.hover_thrust, abs=1e-15)
    assert att.roll == 0.0 and att.pitch == 0.0 and att.yaw == 0.0
    np.testing.assert_array_equal(state.integral, 0.0)
    # facing east (ENU yaw 0) is NED yaw +90 deg: a pure yaw quaternion
    east = enu_accel_to_attitude_ned(np.zeros(3), 0.0)
    np.testing.assert_allclose(east.q, [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)], atol=1e-15)
    assert east.yaw == pytest.approx(np.pi / 2)


def test_frame_conversion_signs():
    # heading north: accelerating east is a roll to the right, north is nose down
    east = enu_accel_to_attitude_ned(np.array([2.0, 0.0, 0.0]), np.pi / 2)
    assert east.roll == pytest.approx(np.arctan(2.0 / GRAVITY))
    half = 0.5 * np.arctan(2.0 / GRAVITY)  # a pure roll about body x (north)
    np.testing.assert_allclose(east.q, [np.cos(half), np.sin(half), 0.0, 0.0], atol=1e-15)
    assert east.pitch == pytest.approx(0.0, abs=1e-15)
    north = enu_accel_to_attitude_ned(np.array([0.0, 2.0, 0.0]), np.pi / 2)
    assert north.pitch == pytest.approx(-np.arctan(2.0 / GRAVITY))
    assert north.roll == pytest.approx(0.0, abs=1e-15)
    assert north.thrust == pytest.approx(np.hypot(2.0, GRAVITY) * LIM.hover_thrust / GRAVITY)
    np.testing.assert_allclose(quat_to_thrust_axis_enu(north.q),
                               np.array([0.0, 2.0, GRAVITY]) / np.hypot(2.0, GRAVITY))
    assert yaw_enu_to_ned(0.0) == pytest.approx(np.pi / 2)
    assert yaw_enu_to_ned(np.pi) == pytest.approx(-np.pi / 2)


def test_output_limits_for_extreme_commands():
    rng = np.random.default_rng(0)
    a = np.vstack([rng.normal(scale=20.0, size=(200, 3)),
                   [[0, 0, -50.0], [0, 0, 100.0], [100.0, 0, 0], [0, 0, -GRAVITY]]])
    att = enu_accel_to_attitude_ned(a, rng.uniform(-np.pi, np.pi, size=a.shape[0]))
    assert np.all(att.thrust >= LIM.thr_min - 1e-12) and np.all(att.thrust <= LIM.thr_max + 1e-12)
    np.testing.assert_allclose(np.linalg.norm(att.q, axis=1), 1.0, atol=1e-12)
    tilt = np.arccos(np.clip(quat_to_thrust_axis_enu(att.q)[:, 2], -1, 1))
    assert tilt.max() <= LIM.tilt_max + 1e-9
    np.testing.assert_allclose(quat_to_thrust_axis_enu(att.q)[:, 2], np.cos(att.roll) *
                               np.cos(att.pitch), atol=1e-12)


def test_limit_accel_saturation_flags():
    a, sat = limit_accel(np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 0.0, 50.0]]))
    np.testing.assert_array_equal(sat, [[False] * 3, [True, True, False], [False, False, True]])
    assert a[1, 0] == pytest.approx(GRAVITY * np.tan(LIM.tilt_max))
    assert a[2, 2] == pytest.approx(LIM.f_max - GRAVITY)


def test_integrator_is_clamped():
    state = PIState.zeros()
    p, ref = np.array([0.0, 0.0, 0.5]), np.zeros(3)
    for _ in range(150):  # 15 s of a constant 0.5 m error (unsaturated command)
        a, state = cascade_pi(state, p, np.zeros(3), ref, np.zeros(3), np.zeros(3), 0.1)
    g = DEFAULT_GAINS
    for _ in range(1500):  # and longer: Kiv is small
        a, state = cascade_pi(state, p, np.zeros(3), ref, np.zeros(3), np.zeros(3), 0.1)
    assert state.integral[2] == pytest.approx(LIM.i_max_accel / g.kiv)
    assert a[2] == pytest.approx(-g.kpv * g.kpx * 0.5 - LIM.i_max_accel)


def test_saturated_axes_stop_integrating():
    state = PIState(np.array([0.1, 0.2, 0.3]))
    p = np.array([50.0, 0.0, 0.5])  # far east: the tilt limit cuts the horizontal command
    _, new = cascade_pi(state, p, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), 0.1)
    np.testing.assert_array_equal(new.integral[:2], [0.1, 0.2])  # frozen
    # vertical still integrates (e = Kpx * 0.5 m)
    assert new.integral[2] == pytest.approx(0.3 + DEFAULT_GAINS.kpx * 0.5 * 0.1)


def test_vectorised_equals_per_vehicle():
    rng = np.random.default_rng(1)
    p, v, r = rng.normal(size=(3, 5, 3))
    ff = rng.normal(size=(5, 3))
    st = PIState(rng.normal(size=(5, 3)) * 0.3)
    yaw = rng.uniform(-3, 3, size=5)
    att, new = position_control(st, p, v, r, np.zeros((5, 3)), ff, yaw, DT)
    for k in range(5):
        att_k, new_k = position_control(PIState(st.integral[k]), p[k], v[k], r[k], np.zeros(3),
                                        ff[k], yaw[k], DT)
        np.testing.assert_allclose(att.q[k], att_k.q, atol=1e-14)
        np.testing.assert_allclose(att.thrust[k], att_k.thrust, atol=1e-14)
        np.testing.assert_allclose(new.integral[k], new_k.integral, atol=1e-14)


def test_feed_forward_passes_through():
    a, _ = cascade_pi(PIState.zeros(), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3),
                      np.array([1.0, -2.0, 0.5]), DT)
    np.testing.assert_allclose(a, [1.0, -2.0, 0.5])


def test_invalid_inputs_raise():
    with pytest.raises(ValueError, match="dt"):
        cascade_pi(PIState.zeros(), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3),
                   np.zeros(3), 0.0)
    with pytest.raises(ValueError):
        ThrustLimits(hover_thrust=0.95)


def _airborne_vehicle():
    """The emulated PX4 quad (SIH 1 kg, drag 1 N s/m), hovering at 5 m in offboard mode."""
    import math

    from protocol.px4 import FlightMode, MainMode
    from vehicle_emulator.commander import ACCEPTED
    from vehicle_emulator.control import TrajectorySetpoint
    from vehicle_emulator.dynamics import STEP_S
    from vehicle_emulator.params import ParamStore
    from vehicle_emulator.vehicle import VehicleModel

    v = VehicleModel(ParamStore())
    v.set_param("MIS_TAKEOFF_ALT", 5.0)
    assert v.commander.arm(v.state, v.now) == ACCEPTED
    assert v.commander.takeoff(v.state, v.now, math.nan, 0.0) == ACCEPTED
    for _ in range(round(20.0 / STEP_S)):
        v.step()
        if (v.commander.mode == FlightMode.HOLD and abs(v.state.velocity[2]) < 0.05
                and abs(v.state.position[2] + 5.0) < 0.05):
            break
    for _ in range(50):
        v.offboard_setpoint(TrajectorySetpoint(tuple(v.state.position), (0.0, 0.0, 0.0),
                                               (math.nan,) * 3, math.nan))
        v.step()
    assert v.commander.set_mode(MainMode.OFFBOARD, 0, v.state, v.now) == ACCEPTED
    return v


def _fly_vehicle(ref, seconds, lead=0.0, ref_delay=0.0):
    """The GCS loop at 50 Hz on the vehicle model: (t, ENU position) rows, relative to start.

    ``ref(t)`` -> (p, v, a) relative to the start; the feed-forward is ``a(t + lead)`` plus
    drag at the reference velocity, the feedback compares against ``ref(t - ref_delay)``
    (what HuntController does in attitude mode)."""
    from protocol.frames import ned_to_enu
    from vehicle_emulator.control import AttitudeSetpoint
    from vehicle_emulator.dynamics import STEP_S

    v = _airborne_vehicle()
    p0 = np.array(ned_to_enu(v.state.position))
    state, rows = PIState.zeros(), []
    for k in range(round(seconds / DT)):
        t = k * DT
        p = np.array(ned_to_enu(v.state.position)) - p0
        vel = np.array(ned_to_enu(v.state.velocity))
        pr, vr, _ = ref(t - ref_delay)
        ff = ref(t + lead)[2] + 1.0 * ref(t)[1]  # SIH_KDV / SIH_MASS = 1/s
        att, state = position_control(state, p, vel, pr, vr, ff, np.pi / 2, DT)
        sp = AttitudeSetpoint(tuple(float(c) for c in att.q), float(att.thrust))
        for _ in range(round(DT / STEP_S)):
            v.offboard_setpoint(sp)
            v.step()
        rows.append((t, *p))
    return np.array(rows)


def test_closed_loop_step_on_the_vehicle_model():
    # 2 m east, no feed-forward: the cascade PI alone on PX4's attitude loop.
    goal = np.array([2.0, 0.0, 0.0])
    rows = _fly_vehicle(lambda t: (goal, np.zeros(3), np.zeros(3)), 8.0)
    x, off = rows[:, 1], np.linalg.norm(rows[:, 1:] - goal, axis=1)
    settle = rows[np.nonzero(off > 0.1)[0].max() + 1, 0]
    assert x.max() - 2.0 < 0.06  # measured 0.034 m overshoot (1.7 %)
    assert settle < 6.0  # measured 5.7 s to stay within 0.1 m (overdamped, Kpx 0.6 1/s)
    assert np.abs(rows[:, 3]).max() < 0.05  # altitude held: measured 0.018 m


def test_trajectory_tracking_on_the_vehicle_model():
    # 6 m east at 5 m/s^2 (jerk window 0.3 s, 2.5 s): the hunt's feed-forward and delay.
    from gcs.hunt.trajectory import TrajectoryLimits, time_parameterise

    traj = time_parameterise(np.array([[0.0, 0.0, 0.0], [6.0, 0.0, 0.0]]),
                             TrajectoryLimits(jerk_time_s=0.3))
    rows = _fly_vehicle(traj.sample, 5.0, lead=0.1, ref_delay=0.2)
    x = rows[:, 1]
    off = np.linalg.norm(rows[:, 1:] - [6.0, 0.0, 0.0], axis=1)
    settle = rows[np.nonzero(off > 0.1)[0].max() + 1, 0]
    assert x.max() - 6.0 < 0.08  # measured 0.040 m (0.36 m with the old gains, no delay)
    assert settle < 3.0  # measured 2.68 s (the plan itself takes 2.5 s)
    assert np.abs(np.diff(x)).sum() < 6.1  # measured 6.058 m flown (6.80 m before)
