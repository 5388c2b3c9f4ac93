"""The Fleet's pure parts: frame conversions, setpoint encoding, connection strings, config.

No processes: these pin the formulas the end-to-end tests rely on.
"""

from __future__ import annotations

import math

import pytest

from gcs.fleet import Fleet, LocalFrame, attitude_q_ned, parse_connection, q_ned_from_euler
from gcs.fleet import frames as fr
from gcs.fleet.connection import ConnectionSpec, sitl_connections
from gcs.fleet.setpoints import (
    AttitudeTarget,
    PositionTarget,
    attitude_target_message,
    position_target_message,
)
from protocol.geodesy import GeoOrigin
from protocol.mavlink import mavlink
from protocol.px4 import DEFAULT_ORIGIN

WORLD = GeoOrigin(*DEFAULT_ORIGIN)


def test_local_frame_from_gps_global_origin_sits_at_the_spawn_point():
    east, north = 123.4, -56.7  # as the emulator places its local origin
    lat, lon = WORLD.reproject(north, east)
    f = LocalFrame.from_global_origin(WORLD, lat, lon, WORLD.alt_m + 2.0)
    assert (f.east, f.north, f.up) == pytest.approx((east, north, 2.0), abs=1e-6)
    assert f.source == "GPS_GLOBAL_ORIGIN"


def test_local_frame_from_home_subtracts_homes_local_offset():
    origin_frame = LocalFrame(10.0, -20.0, 1.0, "GPS_GLOBAL_ORIGIN")
    home_ned = (2.0, -3.0, -0.5)  # home 2 m north, 3 m west, 0.5 m above the local origin
    home_world = origin_frame.position_to_world(home_ned)
    lat, lon, alt = fr.world_to_global(WORLD, home_world)
    f = LocalFrame.from_home(WORLD, lat, lon, alt, home_ned)
    assert (f.east, f.north, f.up) == pytest.approx((10.0, -20.0, 1.0), abs=1e-6)
    assert f.source == "HOME_POSITION"


def test_position_and_vector_conversions_are_inverse():
    f = LocalFrame(10.0, -20.0, 1.0, "GPS_GLOBAL_ORIGIN")
    assert f.position_to_world((1.0, 2.0, -3.0)) == (12.0, -19.0, 4.0)
    assert f.position_to_local((12.0, -19.0, 4.0)) == (1.0, 2.0, -3.0)
    assert fr.vector_to_world((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)
    assert fr.vector_to_local(fr.vector_to_world((1.0, 2.0, 3.0))) == (1.0, 2.0, 3.0)
    p = (3.0, -4.0, 5.0)
    assert fr.global_to_world(WORLD, *fr.world_to_global(WORLD, p)) == pytest.approx(p, abs=1e-6)


@pytest.mark.parametrize(
    "yaw_ned,yaw_enu",
    [(0.0, math.pi / 2), (math.pi / 2, 0.0), (math.pi, -math.pi / 2), (-math.pi / 2, math.pi)],
)
def test_yaw_conversion(yaw_ned, yaw_enu):
    assert abs(fr.wrap_pi(fr.yaw_to_world(yaw_ned) - yaw_enu)) < 1e-12
    assert abs(fr.wrap_pi(fr.yaw_to_local(yaw_enu) - yaw_ned)) < 1e-12


def test_quaternions():
    assert q_ned_from_euler(0.0, 0.0, 0.0) == pytest.approx((1.0, 0.0, 0.0, 0.0))
    y = 0.7
    assert q_ned_from_euler(0.0, 0.0, y) == pytest.approx((math.cos(y / 2), 0, 0, math.sin(y / 2)))
    assert attitude_q_ned(0.0, 0.0, math.pi / 2) == pytest.approx((1.0, 0.0, 0.0, 0.0))  # north
    w, x, y_, z = q_ned_from_euler(0.1, -0.2, 0.3)
    assert w * w + x * x + y_ * y_ + z * z == pytest.approx(1.0)


def test_position_target_masks_match_px4_conventions():
    assert PositionTarget((0, 0, 1)).type_mask == 3576  # position only
    assert PositionTarget((0, 0, 1), yaw=0.0).type_mask == 2552  # MAVSDK's position mask
    assert PositionTarget((0, 0, 1), (1, 0, 0), yaw=0.0).type_mask == 2496
    assert PositionTarget(None, (1, 0, 0), yaw=0.0).type_mask == 2503
    assert PositionTarget((0, 0, 1), (1, 0, 0), (0, 1, 0), 0.0).type_mask == 2048
    with pytest.raises(ValueError):
        PositionTarget(None)
    with pytest.raises(ValueError):
        PositionTarget((0.0, math.nan, 1.0))


def test_position_target_message_is_in_the_vehicles_local_ned():
    f = LocalFrame(10.0, -20.0, 0.0, "GPS_GLOBAL_ORIGIN")
    t = PositionTarget((12.0, -19.0, 4.0), (1.0, 2.0, 0.5), (0.0, 0.0, 1.0), yaw=0.0)
    m = position_target_message(t, f, 21, 1)
    assert (m.target_system, m.target_component) == (21, 1)
    assert m.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED
    assert (m.x, m.y, m.z) == (1.0, 2.0, -4.0)
    assert (m.vx, m.vy, m.vz) == (2.0, 1.0, -0.5)
    assert (m.afx, m.afy, m.afz) == (0.0, 0.0, -1.0)
    assert m.yaw == pytest.approx(math.pi / 2)  # facing east


def test_attitude_target_message():
    m = attitude_target_message(AttitudeTarget((1.0, 0.0, 0.0, 0.0), 0.49), 22, 1)
    assert m.type_mask == 7 and list(m.q) == [1.0, 0.0, 0.0, 0.0] and m.thrust == 0.49
    with pytest.raises(ValueError):
        AttitudeTarget((1.0, 0.0, 0.0, 0.0), 1.2)
    with pytest.raises(ValueError):
        AttitudeTarget((2.0, 0.0, 0.0, 0.0), 0.5)


def test_connection_strings():
    assert parse_connection("udpin://127.0.0.1:14540") == ConnectionSpec(
        "udpin", "127.0.0.1", 14540
    )
    assert parse_connection("udpout://10.0.0.2:14580") == ConnectionSpec(
        "udpout", "10.0.0.2", 14580
    )
    assert parse_connection("udpin:0.0.0.0:14541") == ConnectionSpec("udpin", "0.0.0.0", 14541)
    assert str(parse_connection("udpin://127.0.0.1:14540")) == "udpin://127.0.0.1:14540"
    for bad in (
        "tcp://1.2.3.4:5",
        "udpin://:14540",
        "udpin://h:x",
        "udpin://h:70000",
        "udpout://0.0.0.0:1",
    ):
        with pytest.raises(ValueError):
            parse_connection(bad)
    assert sitl_connections(range(20, 22)) == {
        21: ConnectionSpec("udpin", "127.0.0.1", 14560),
        22: ConnectionSpec("udpin", "127.0.0.1", 14561),
    }


def test_fleet_arguments_are_checked():
    with pytest.raises(ValueError):
        Fleet()
    with pytest.raises(ValueError):
        Fleet(["udpin://127.0.0.1:14540"], count=1)
    with pytest.raises(ValueError, match="same udpin"):
        Fleet({1: "udpin://127.0.0.1:14540", 2: "udpin://127.0.0.1:14540"})
    with pytest.raises(ValueError, match="gcs_sysid"):
        Fleet(count=1, gcs_sysid=1)
    with pytest.raises(ValueError, match="speed_factor"):
        Fleet(count=1, speed_factor=0.0)
    f = Fleet(["udpin://127.0.0.1:14540", "udpout://127.0.0.1:14581"])
    assert sorted(f.vehicles) == [1, 2] and f[2].connection.mode == "udpout"
