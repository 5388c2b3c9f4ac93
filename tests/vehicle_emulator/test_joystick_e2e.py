"""A GCS joystick flies Position mode over real UDP: MANUAL_CONTROL at 20 Hz from
pymavlink, as QGroundControl sends it with a joystick (PX4's COM_RC_IN_MODE default takes
it as manual control). Without it the manual modes are refused; with it, pitch forward
flies north at the speed PX4's stick shaping gives, centred sticks hold, and when it stops
NAV_RCL_ACT (Return) follows after COM_RC_LOSS_T."""

from __future__ import annotations

import math

import pytest

from protocol.mavlink import mavlink
from protocol.px4 import FlightMode, MainMode
from tests.mavclient import MavClient, SetpointStream, manual_control, takeoff_and_hold
from vehicle_emulator.manual import expo_deadzone

M = mavlink
SPEED = 2.0  # 20 Hz wall is 10 Hz simulation: well inside COM_RC_LOSS_T 0.5 s
INSTANCE = 33
SYSID = INSTANCE + 1
pytestmark = pytest.mark.timeout(120)


def positions(c: MavClient, seconds: float) -> list:
    """LOCAL_POSITION_NED over ``seconds`` of simulation time."""
    out = [c.wait("LOCAL_POSITION_NED", 5)]
    while out[-1].time_boot_ms - out[0].time_boot_ms < seconds * 1000:
        out.append(c.wait("LOCAL_POSITION_NED", 5))
    return out


def test_joystick_flies_position_mode(processes):
    processes.vehicle(INSTANCE, speed=SPEED)
    c = MavClient(14540 + INSTANCE, sysid=SYSID)
    stick = {"x": 0, "z": 500}
    joystick = SetpointStream(c, lambda: manual_control(SYSID, stick["x"], 0, stick["z"]), 20.0)
    try:
        c.heartbeat()
        c.wait("HEARTBEAT", 15)
        takeoff_and_hold(c, 4.0)
        assert c.set_mode(MainMode.POSCTL) == M.MAV_RESULT_TEMPORARILY_REJECTED  # no joystick
        with joystick:
            t0 = c.boot_s()  # a few joystick frames first: 0.5 s of vehicle time
            c.wait("ATTITUDE", 5, lambda m: m.time_boot_ms / 1000.0 > t0 + 0.5)
            assert c.set_mode(MainMode.POSCTL) == M.MAV_RESULT_ACCEPTED
            hb = c.wait("HEARTBEAT", 5, lambda h: h.custom_mode == FlightMode.POSCTL)
            assert hb.base_mode & M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
            # Centred sticks hold.
            held = positions(c, 4.0)
            drift = max(math.dist((m.x, m.y, m.z), (held[0].x, held[0].y, held[0].z)) for m in held)
            assert drift < 0.3, drift
            # Half pitch forward (heading north): north at 0.23 x MPC_VEL_MANUAL.
            stick["x"] = 500
            # (The velocity integrator, MPC_XY_VEL_I_ACC 0.4, works off SIH's drag of
            # 1 N s/m slowly, as in PX4's SIH: measure once 12 m are flown.)
            c.wait("LOCAL_POSITION_NED", 20, lambda m: m.x > held[0].x + 12.0)
            fly = positions(c, 4.0)
            expected = expo_deadzone(0.5, 0.6, 0.1) * 10.0  # 2.30 m/s
            speed = (fly[-1].x - fly[0].x) / ((fly[-1].time_boot_ms - fly[0].time_boot_ms) / 1e3)
            print(f"joystick: {speed:.2f} m/s north for {expected:.2f} m/s commanded")
            assert speed == pytest.approx(expected, rel=0.15)
            assert abs(fly[-1].y - fly[0].y) < 0.3 and abs(fly[-1].z - held[0].z) < 0.3
            # Centred again: brakes, then holds within 0.3 m.
            stick["x"] = 0
            c.wait("LOCAL_POSITION_NED", 20, lambda m: math.hypot(m.vx, m.vy) < 0.05)
            rest = positions(c, 4.0)
            drift = max(math.dist((m.x, m.y, m.z), (rest[0].x, rest[0].y, rest[0].z)) for m in rest)
            assert drift < 0.3, drift
        # The joystick is gone: PX4's manual control loss failsafe, NAV_RCL_ACT 2 Return.
        c.wait("STATUSTEXT", 10, lambda t: t.text.startswith("Failsafe activated: manual"))
        c.wait("HEARTBEAT", 5, lambda h: h.custom_mode == FlightMode.RTL)
    finally:
        joystick.stop()
        c.close()
