"""The MAVLink boundary's frame conversions: each vehicle's local NED <-> the world ENU frame.

The world frame is ENU (x east, y north, z up, metres) around one shared
geodetic origin (:class:`protocol.geodesy.GeoOrigin`, the same projection the
emulator uses). Each vehicle reports LOCAL_POSITION_NED relative to its own
local origin, whose geodetic position comes from GPS_GLOBAL_ORIGIN or, failing
that, from HOME_POSITION (home's lat/lon/alt minus home's own local offset).
With (north0, east0) = origin.project(local origin) and up0 = its altitude
minus origin.alt:

    world_x = east0 + y_ned        y_ned = world_x - east0
    world_y = north0 + x_ned       x_ned = world_y - north0
    world_z = up0 - z_ned          z_ned = up0 - world_z

Vectors (velocity, acceleration) only swap and flip axes: (e, n, u) = (y, x, -z).
Yaw: yaw_enu = pi/2 - yaw_ned (wrapped to [-pi, pi]), and back the same way.
Nothing else in the ground station converts frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from protocol.geodesy import GeoOrigin

Vec3 = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]  # w, x, y, z


@dataclass(frozen=True)
class LocalFrame:
    """Where one vehicle's local NED origin sits in the world ENU frame (metres)."""

    east: float
    north: float
    up: float
    source: str  # the message it came from: "GPS_GLOBAL_ORIGIN" or "HOME_POSITION"

    @classmethod
    def from_global_origin(
        cls, world: GeoOrigin, lat_deg: float, lon_deg: float, alt_m: float
    ) -> LocalFrame:
        """From GPS_GLOBAL_ORIGIN: the geodetic position of local (0, 0, 0)."""
        north, east = world.project(lat_deg, lon_deg)
        return cls(east, north, alt_m - world.alt_m, "GPS_GLOBAL_ORIGIN")

    @classmethod
    def from_home(
        cls, world: GeoOrigin, lat_deg: float, lon_deg: float, alt_m: float, home_ned: Vec3
    ) -> LocalFrame:
        """From HOME_POSITION: home's geodetic position and its local NED (x, y, z)."""
        north, east = world.project(lat_deg, lon_deg)
        x, y, z = home_ned
        # Local origin = home minus its local offset; z is down, so the origin is z higher.
        return cls(east - y, north - x, alt_m + z - world.alt_m, "HOME_POSITION")

    def position_to_world(self, ned: Vec3) -> Vec3:
        x, y, z = ned
        return (self.east + y, self.north + x, self.up - z)

    def position_to_local(self, enu: Vec3) -> Vec3:
        e, n, u = enu
        return (n - self.north, e - self.east, self.up - u)

    def distance_to(self, other: LocalFrame) -> float:
        return math.dist((self.east, self.north, self.up), (other.east, other.north, other.up))


def vector_to_world(ned: Vec3) -> Vec3:
    """A free vector (velocity, acceleration) from NED to ENU."""
    return (ned[1], ned[0], -ned[2])


def vector_to_local(enu: Vec3) -> Vec3:
    """A free vector from ENU to NED."""
    return (enu[1], enu[0], -enu[2])


def wrap_pi(angle: float) -> float:
    return math.remainder(angle, 2.0 * math.pi)


def yaw_to_world(yaw_ned: float) -> float:
    """Heading clockwise from north -> angle counter-clockwise from east."""
    return wrap_pi(math.pi / 2.0 - yaw_ned)


def yaw_to_local(yaw_enu: float) -> float:
    return wrap_pi(math.pi / 2.0 - yaw_enu)


def world_to_global(world: GeoOrigin, enu: Vec3) -> tuple[float, float, float]:
    """A world ENU point as (lat deg, lon deg, alt m AMSL)."""
    lat, lon = world.reproject(enu[1], enu[0])
    return lat, lon, world.alt_m + enu[2]


def global_to_world(world: GeoOrigin, lat_deg: float, lon_deg: float, alt_m: float) -> Vec3:
    north, east = world.project(lat_deg, lon_deg)
    return (east, north, alt_m - world.alt_m)


def q_ned_from_euler(roll: float, pitch: float, yaw_ned: float) -> Quaternion:
    """Attitude quaternion (w, x, y, z) of body FRD in NED from ZYX Euler angles."""
    cr, sr = math.cos(roll / 2.0), math.sin(roll / 2.0)
    cp, sp = math.cos(pitch / 2.0), math.sin(pitch / 2.0)
    cy, sy = math.cos(yaw_ned / 2.0), math.sin(yaw_ned / 2.0)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def attitude_q_ned(roll: float, pitch: float, yaw_enu: float) -> Quaternion:
    """SET_ATTITUDE_TARGET quaternion from roll, pitch (body FRD) and a world ENU heading."""
    return q_ned_from_euler(roll, pitch, yaw_to_local(yaw_enu))
