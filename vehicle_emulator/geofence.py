"""PX4's geofence: uploaded inclusion/exclusion polygons and circles plus GF_MAX_HOR_DIST
and GF_MAX_VER_DIST, checked against the vehicle's position (PX4's navigator geofence).

A position breaches the fence when it is outside every inclusion zone (if there are
any), inside an exclusion zone, farther than GF_MAX_HOR_DIST from home horizontally or
higher than GF_MAX_VER_DIST above home (0 disables either). With GF_PREDICT 1 PX4 checks
the point where the vehicle would come to rest braking at MPC_ACC_HOR, so it reacts
before it crosses. The commander applies GF_ACTION: 0 none, 1 warning, 2 Hold,
3 Return, 4 Terminate, 5 Land.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .params import ParamStore
from .rotation import Vec3

XY = tuple[float, float]


@dataclass(frozen=True)
class Polygon:
    """A fence polygon in the local frame: inclusion or exclusion."""

    vertices: tuple[XY, ...]  # local (north, east)
    inclusion: bool

    def contains(self, x: float, y: float) -> bool:
        inside = False
        pts = self.vertices
        j = len(pts) - 1
        for i in range(len(pts)):
            xi, yi = pts[i]
            xj, yj = pts[j]
            if (yi > y) != (yj > y):
                x_cross = xi + (y - yi) * (xj - xi) / (yj - yi)
                if x < x_cross:
                    inside = not inside
            j = i
        return inside


@dataclass(frozen=True)
class Circle:
    """A fence circle in the local frame: inclusion or exclusion."""

    center: XY
    radius: float
    inclusion: bool

    def contains(self, x: float, y: float) -> bool:
        return math.hypot(x - self.center[0], y - self.center[1]) <= self.radius


@dataclass
class Geofence:
    """The uploaded fence items and PX4's GF_* limits; tells whether a point breaches them."""

    zones: list[Polygon | Circle] = field(default_factory=list)

    def load(self, zones: list[Polygon | Circle]) -> None:
        self.zones = zones

    def breach(self, position: Vec3, velocity: Vec3, home: Vec3, p: ParamStore) -> str | None:
        """Why the (predicted) position breaches the fence, or None."""
        x, y, z = position
        if p["GF_PREDICT"] >= 1:
            acc = max(p["MPC_ACC_HOR"], 0.1)
            vh = math.hypot(velocity[0], velocity[1])
            k = vh / (2.0 * acc)
            x, y = x + velocity[0] * k, y + velocity[1] * k
            if velocity[2] < 0:
                z += velocity[2] * -velocity[2] / (2.0 * acc)
        max_hor, max_ver = p["GF_MAX_HOR_DIST"], p["GF_MAX_VER_DIST"]
        if max_hor > 0 and math.hypot(x - home[0], y - home[1]) > max_hor:
            return "too far from home"
        if max_ver > 0 and home[2] - z > max_ver:
            return "too high"
        inclusions = [zn for zn in self.zones if zn.inclusion]
        if inclusions and not any(zn.contains(x, y) for zn in inclusions):
            return "outside inclusion zone"
        if any(zn.contains(x, y) for zn in self.zones if not zn.inclusion):
            return "inside exclusion zone"
        return None


__all__ = ["Circle", "Geofence", "Polygon"]
