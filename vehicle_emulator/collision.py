"""Collision checks: the vehicle as a sphere against obstacles and other vehicles.

Pure. A vehicle of radius ``r`` at ``p`` touches an obstacle when the distance from ``p`` to
the obstacle's surface is below ``r`` (or ``p`` is inside it), and touches another vehicle
when their centres are closer than the sum of their radii (``2 r`` for two equal vehicles).
The ground is not an obstacle (vehicles land on it).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from protocol.constants import VEHICLE_RADIUS_M
from protocol.payloads import Obstacle


@dataclass(frozen=True)
class Hit:
    """Something a vehicle touches: ``what`` is 'obstacle' or 'vehicle', ``id`` the obstacle id
    or the other vehicle's sysid (as a string); ``clearance_m`` the distance between surfaces
    (negative: penetration depth)."""

    what: Literal["obstacle", "vehicle"]
    id: str
    clearance_m: float

    @property
    def label(self) -> str:
        """'obstacle:<id>' or 'vehicle:<sysid>', as VehicleTruth.last_hit carries it."""
        return f"{self.what}:{self.id}"


def obstacle_distance(point: ArrayLike, obstacle: Obstacle) -> float:
    """Signed distance (m) from a point to the obstacle's surface; negative inside."""
    p = np.asarray(point, dtype=float).reshape(3)
    c = np.asarray(obstacle.centre, dtype=float)
    if obstacle.kind == "sphere":
        return float(np.linalg.norm(p - c) - obstacle.radius)
    if obstacle.kind == "cylinder":
        radial = math.hypot(p[0] - c[0], p[1] - c[1]) - obstacle.radius
        mid = c[2] + obstacle.height / 2.0
        axial = abs(p[2] - mid) - obstacle.height / 2.0
        if radial <= 0.0 and axial <= 0.0:
            return float(max(radial, axial))
        return float(math.hypot(max(radial, 0.0), max(axial, 0.0)))
    q = np.abs(p - c) - np.asarray(obstacle.half_extents, dtype=float)
    outside = float(np.linalg.norm(np.maximum(q, 0.0)))
    inside = float(min(np.max(q), 0.0))
    return outside + inside


def check_obstacles(
    position: ArrayLike,
    obstacles: Iterable[Obstacle],
    radius: float = VEHICLE_RADIUS_M,
    t: float | None = None,
) -> tuple[Hit, ...]:
    """The obstacles a vehicle sphere touches, nearest first.

    When ``t`` is given, moving obstacles are first extrapolated to that simulation time.
    A non-finite position touches nothing.
    """
    p = np.asarray(position, dtype=float).reshape(3)
    if not np.all(np.isfinite(p)):
        return ()
    hits = []
    for obstacle in obstacles:
        current = obstacle.at(t) if t is not None and obstacle.is_moving else obstacle
        clearance = obstacle_distance(p, current) - radius
        if clearance < 0.0:
            hits.append(Hit("obstacle", obstacle.id, clearance))
    return tuple(sorted(hits, key=lambda h: h.clearance_m))


def check_vehicles(
    position: ArrayLike,
    others: Mapping[int, ArrayLike] | Sequence[tuple[int, ArrayLike]],
    radius: float = VEHICLE_RADIUS_M,
    other_radii: Mapping[int, float] | None = None,
) -> tuple[Hit, ...]:
    """The other vehicles a vehicle sphere touches, nearest first.

    ``others`` maps sysid to position (or is a sequence of (sysid, position)); a vehicle's
    radius is ``other_radii[sysid]`` when given, else ``radius``. Vectorised over vehicles.
    """
    items = list(others.items()) if isinstance(others, Mapping) else list(others)
    p = np.asarray(position, dtype=float).reshape(3)
    if not items or not np.all(np.isfinite(p)):
        return ()
    sysids = [int(s) for s, _ in items]
    q = np.asarray([np.asarray(pos, dtype=float).reshape(3) for _, pos in items])
    radii = np.asarray(
        [radius if other_radii is None else other_radii.get(s, radius) for s in sysids],
        dtype=float,
    )
    distance = np.linalg.norm(q - p, axis=1)
    clearance = distance - (radius + radii)
    touching = np.isfinite(clearance) & (clearance < 0.0)
    hits = [Hit("vehicle", str(sysids[i]), float(clearance[i])) for i in np.flatnonzero(touching)]
    return tuple(sorted(hits, key=lambda h: h.clearance_m))


def check_collisions(
    position: ArrayLike,
    obstacles: Iterable[Obstacle],
    others: Mapping[int, ArrayLike] | Sequence[tuple[int, ArrayLike]],
    radius: float = VEHICLE_RADIUS_M,
    t: float | None = None,
    other_radii: Mapping[int, float] | None = None,
) -> tuple[Hit, ...]:
    """Everything the vehicle touches (obstacles and vehicles), nearest first."""
    hits = check_obstacles(position, obstacles, radius, t) + check_vehicles(
        position, others, radius, other_radii
    )
    return tuple(sorted(hits, key=lambda h: h.clearance_m))
