"""MAV_CMD_DO_ORBIT over real UDP with pymavlink: the vehicle reports PX4's Orbit mode
(POSCTL main mode, ORBIT sub mode) and circles the centre at the radius and speed asked."""

from __future__ import annotations

import math

import pytest

from protocol.geodesy import GeoOrigin
from protocol.mavlink import mavlink
from protocol.px4 import DEFAULT_ORIGIN, FlightMode
from tests.mavclient import MavClient, takeoff_and_hold

M = mavlink
SPEED = 4.0
INSTANCE = 32
SYSID = INSTANCE + 1
pytestmark = pytest.mark.timeout(120)
RADIUS, VELOCITY, CENTER = 4.0, 1.5, (3.0, -2.0)  # m, m/s, local north/east m


def test_orbit_circles_at_its_radius_and_speed(processes):
    processes.vehicle(INSTANCE, speed=SPEED)
    c = MavClient(14540 + INSTANCE, sysid=SYSID)
    try:
        c.heartbeat()
        c.wait("HEARTBEAT", 15)
        takeoff_and_hold(c, 5.0)
        lat, lon = GeoOrigin(*DEFAULT_ORIGIN).reproject(*CENTER)
        c.send(
            M.MAVLink_command_int_message(
                SYSID, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_ORBIT, 0, 0,
                RADIUS, VELOCITY, M.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER, 0,
                int(round(lat * 1e7)), int(round(lon * 1e7)), 6.0,
            )
        )  # fmt: skip
        ack = c.wait("COMMAND_ACK", 5, lambda a: a.command == M.MAV_CMD_DO_ORBIT)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        hb = c.wait("HEARTBEAT", 5, lambda h: h.custom_mode == FlightMode.ORBIT)
        assert hb.base_mode & M.MAV_MODE_FLAG_AUTO_ENABLED
        status = c.wait("ORBIT_EXECUTION_STATUS", 5)
        assert status.radius == pytest.approx(RADIUS)
        assert (status.x, status.y) == (int(round(lat * 1e7)), int(round(lon * 1e7)))
        # Onto the circle, then 20 s (simulation) of circling.
        start = c.wait("LOCAL_POSITION_NED", 5).time_boot_ms / 1000.0
        c.wait("LOCAL_POSITION_NED", 30, lambda m: m.time_boot_ms / 1000.0 > start + 12.0)
        samples = []
        while not samples or samples[-1][0] - samples[0][0] < 20.0:
            m = c.wait("LOCAL_POSITION_NED", 5)
            samples.append((m.time_boot_ms / 1000.0, m.x - CENTER[0], m.y - CENTER[1], m.z))
        radii = [math.hypot(x, y) for _, x, y, _ in samples]
        angle = [math.atan2(y, x) for _, x, y, _ in samples]
        turned = sum(
            math.remainder(b - a, 2 * math.pi) for a, b in zip(angle[:-1], angle[1:], strict=True)
        )
        omega = turned / (samples[-1][0] - samples[0][0])
        mean_r = sum(radii) / len(radii)
        print(f"orbit: mean radius {mean_r:.3f} m, {omega:.4f} rad/s ({VELOCITY / RADIUS:.4f})")
        assert mean_r == pytest.approx(RADIUS, abs=0.2)
        assert omega == pytest.approx(VELOCITY / RADIUS, rel=0.1)  # clockwise: angle grows
        assert all(-z == pytest.approx(6.0, abs=0.3) for *_, z in samples)
    finally:
        c.close()
