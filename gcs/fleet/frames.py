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
Yaw: yaw_enu = pi/2 - yaw_ned (wrapped to [-pi, pi)), and back the same way.

The formulas live in :mod:`protocol.frames` (the one module every package
uses); this module is where the ground station applies them: the MAVLink
boundary, the only place in the GCS where a vehicle's local NED meets the
world ENU. What it adds is the boundary's own knowledge: where each local
origin sits (LocalFrame, from GPS_GLOBAL_ORIGIN or HOME_POSITION) and the
geodetic world origin. The names below (``*_to_world``, ``*_to_local``) are
the boundary's words for protocol.frames' functions, not copies of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from protocol.frames import (
    Quat,
    Vec3,
    attitude_quat_ned,
    enu_to_ned,
    ned_to_enu,
    point_enu_to_ned,
    point_ned_to_enu,
    quat_from_euler,
    wrap_pi,
    yaw_enu_to_ned,
    yaw_ned_to_enu,
)
from protocol.geodesy import GeoOrigin

Quaternion = Quat  # w, x, y, z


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

    @property
    def origin_enu(self) -> Vec3:
        """The local origin as a world ENU point."""
        return (self.east, self.north, self.up)

    def position_to_world(self, ned: Vec3) -> Vec3:
        return point_ned_to_enu(ned, self.origin_enu)

    def position_to_local(self, enu: Vec3) -> Vec3:
        return point_enu_to_ned(enu, self.origin_enu)

    def distance_to(self, other: LocalFrame) -> float:
        return math.dist(self.origin_enu, other.origin_enu)


# Free vectors (velocity, acceleration) and headings across the boundary.
vector_to_world = ned_to_enu
vector_to_local = enu_to_ned
yaw_to_world = yaw_ned_to_enu
yaw_to_local = yaw_enu_to_ned


def world_to_global(world: GeoOrigin, enu: Vec3) -> tuple[float, float, float]:
    """A world ENU point as (lat deg, lon deg, alt m AMSL)."""
    lat, lon = world.reproject(enu[1], enu[0])
    return lat, lon, world.alt_m + enu[2]


def global_to_world(world: GeoOrigin, lat_deg: float, lon_deg: float, alt_m: float) -> Vec3:
    north, east = world.project(lat_deg, lon_deg)
    return (east, north, alt_m - world.alt_m)


# SET_ATTITUDE_TARGET quaternions: from NED Euler angles, or from roll, pitch and a
# world ENU heading.
q_ned_from_euler = quat_from_euler
attitude_q_ned = attitude_quat_ned

__all__ = [
    "LocalFrame",
    "Quaternion",
    "Vec3",
    "attitude_q_ned",
    "global_to_world",
    "q_ned_from_euler",
    "vector_to_local",
    "vector_to_world",
    "world_to_global",
    "wrap_pi",
    "yaw_to_local",
    "yaw_to_world",
]
