"""Obstacle values and their pure geometry (ENU metres).

Three shapes, frozen and hashable (tuples of floats, so two pictures of the
same world compare equal):

- :class:`Cylinder`: vertical, centre ``(cx, cy)``, base ``z0``, height ``h``, radius ``r``
  (the paper's obstacle, Fig. 6).
- :class:`Sphere`: centre ``(x, y, z)``, radius.
- :class:`Box`: axis-aligned, centre ``(x, y, z)``, half-sizes ``(hx, hy, hz)``.

:func:`penetration` is the per-sample term of the paper's violation (eq. 6),
``max(1 - d/r, 0)`` with ``d/r`` a normalised distance that is 1 on the
surface: horizontal distance over radius for a cylinder (zero outside its
height range), distance over radius for a sphere, and the largest per-axis
``|p - c| / half`` for a box.

:func:`inflated` grows an obstacle by the vehicle radius plus a margin in every
direction (the cylinder's radius and both ends of its height range).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from protocol.constants import VEHICLE_RADIUS_M
from protocol.payloads import Obstacle as ObstaclePayload


@dataclass(frozen=True)
class Cylinder:
    """Vertical cylinder: axis at ``center`` (x, y), from ``base`` up by ``height``."""

    center: tuple[float, float]
    radius: float
    base: float = 0.0
    height: float = float("inf")

    def __post_init__(self) -> None:
        if len(self.center) != 2:
            raise ValueError(f"cylinder centre must be (x, y), got {self.center!r}")
        if not self.radius > 0.0 or not self.height > 0.0:
            raise ValueError(
                f"cylinder radius and height must be positive, got "
                f"radius={self.radius!r} height={self.height!r}"
            )


@dataclass(frozen=True)
class Sphere:
    """Sphere: ``center`` (x, y, z) and ``radius``."""

    center: tuple[float, float, float]
    radius: float

    def __post_init__(self) -> None:
        if len(self.center) != 3:
            raise ValueError(f"sphere centre must be (x, y, z), got {self.center!r}")
        if not self.radius > 0.0:
            raise ValueError(f"sphere radius must be positive, got {self.radius!r}")


@dataclass(frozen=True)
class Box:
    """Axis-aligned box: ``center`` (x, y, z) and ``half_sizes`` (hx, hy, hz)."""

    center: tuple[float, float, float]
    half_sizes: tuple[float, float, float]

    def __post_init__(self) -> None:
        if len(self.center) != 3 or len(self.half_sizes) != 3:
            raise ValueError("box centre and half sizes must both be 3-tuples")
        if min(self.half_sizes) <= 0.0:
            raise ValueError(f"box half sizes must be positive, got {self.half_sizes!r}")


Obstacle = Cylinder | Sphere | Box

# m: room for the tracking error of a vehicle flying the path at speed, in position control.
# 0.25 (was 0.4): the hunters cut the pillar's curve by 0.09 m at 5 m/s (Fig. 6, 5 seeds, edge
# clearance 0.31 m of 0.4 planned); 0.25 keeps 0.15 m and flies Fig. 6 0.9 % shorter. In SITL
# at speed 4 one run in fifteen came to 0.07 m (no contact).
DEFAULT_MARGIN = 0.25
# Attitude control (the GCS's cascade PI) cuts the curve by 0.15 m: with 0.25 the hunters came
# within 0.11 m and the guard pushed them round (Fig. 6 1.038 x the bound, capture 4.41 s);
# 0.4 flies 1.033 x, 4.06 s. mission.strategies picks it for an attitude-control run.
ATTITUDE_MARGIN = 0.4


def inflated(obstacle: Obstacle, amount: float) -> Obstacle:
    """The obstacle grown by ``amount`` metres in every direction (Minkowski-style)."""
    if amount < 0.0:
        raise ValueError(f"inflation must be non-negative, got {amount!r}")
    if isinstance(obstacle, Cylinder):
        return Cylinder(
            center=obstacle.center,
            radius=obstacle.radius + amount,
            base=obstacle.base - amount,
            height=obstacle.height + 2.0 * amount,
        )
    if isinstance(obstacle, Sphere):
        return Sphere(center=obstacle.center, radius=obstacle.radius + amount)
    if isinstance(obstacle, Box):
        hx, hy, hz = obstacle.half_sizes
        return Box(center=obstacle.center, half_sizes=(hx + amount, hy + amount, hz + amount))
    raise TypeError(f"not an obstacle: {obstacle!r}")


def inflate_all(
    obstacles: Sequence[Obstacle],
    vehicle_radius: float = VEHICLE_RADIUS_M,
    margin: float = DEFAULT_MARGIN,
) -> tuple[Obstacle, ...]:
    """All obstacles inflated by ``vehicle_radius + margin``."""
    return tuple(inflated(o, vehicle_radius + margin) for o in obstacles)


def penetration(obstacle: Obstacle, points: np.ndarray) -> np.ndarray:
    """``max(1 - d/r, 0)`` for points (..., 3): 0 outside, up to 1 at the centre/axis."""
    p = np.asarray(points, dtype=float)
    if isinstance(obstacle, Cylinder):
        dx = p[..., 0] - obstacle.center[0]
        dy = p[..., 1] - obstacle.center[1]
        rel = np.sqrt(dx * dx + dy * dy) * (1.0 / obstacle.radius)
        z = p[..., 2]
        inside_z = (z >= obstacle.base) & (z <= obstacle.base + obstacle.height)
        return np.where(inside_z, np.maximum(1.0 - rel, 0.0), 0.0)
    if isinstance(obstacle, Sphere):
        d = np.linalg.norm(p - np.asarray(obstacle.center), axis=-1)
        return np.maximum(1.0 - d / obstacle.radius, 0.0)
    if isinstance(obstacle, Box):
        rel = np.max(
            np.abs(p - np.asarray(obstacle.center)) / np.asarray(obstacle.half_sizes), axis=-1
        )
        return np.maximum(1.0 - rel, 0.0)
    raise TypeError(f"not an obstacle: {obstacle!r}")


def violation(
    obstacles: Sequence[Obstacle], samples: np.ndarray, sample_axis: int = -1
) -> np.ndarray:
    """Paper eq. 6: sum over obstacles of the mean over samples of the penetration.

    ``samples`` has shape (..., 3); ``sample_axis`` names the sample axis among
    the leading axes ``samples.shape[:-1]`` (default the last of them, i.e.
    samples (..., M, 3)). Returns an array over the other leading axes.
    """
    samples = np.asarray(samples, dtype=float)
    lead = samples.shape[:-1]
    axis = sample_axis % len(lead)
    total = np.zeros(lead[:axis] + lead[axis + 1 :])
    for obstacle in obstacles:
        total = total + penetration(obstacle, samples).mean(axis=axis)
    return total


def signed_distance(obstacle: Obstacle, points: np.ndarray) -> np.ndarray:
    """Euclidean signed distance (m) from points (..., 3) to the surface, negative inside."""
    p = np.asarray(points, dtype=float)
    if isinstance(obstacle, Sphere):
        return np.linalg.norm(p - np.asarray(obstacle.center), axis=-1) - obstacle.radius
    if isinstance(obstacle, Cylinder):
        radial = np.hypot(p[..., 0] - obstacle.center[0], p[..., 1] - obstacle.center[1])
        half = 0.5 * obstacle.height
        mid = obstacle.base + half
        q = np.stack([radial - obstacle.radius, np.abs(p[..., 2] - mid) - half], axis=-1)
    elif isinstance(obstacle, Box):
        q = np.abs(p - np.asarray(obstacle.center)) - np.asarray(obstacle.half_sizes)
    else:
        raise TypeError(f"not an obstacle: {obstacle!r}")
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(np.max(q, axis=-1), 0.0)
    return outside + inside


def surface_normals(obstacle: Obstacle, points: np.ndarray, h: float = 1e-4) -> np.ndarray:
    """Outward unit normals (N, 3) of the signed distance field at points (N, 3)."""
    points = np.asarray(points, dtype=float)
    grad = np.empty_like(points)
    for k in range(3):
        dp = np.zeros(3)
        dp[k] = h
        grad[:, k] = signed_distance(obstacle, points + dp) - signed_distance(obstacle, points - dp)
    norm = np.linalg.norm(grad, axis=1, keepdims=True)
    return np.where(norm > 1e-12, grad / np.maximum(norm, 1e-12), 0.0)


def _segment_blocked_xy(s: np.ndarray, g: np.ndarray, c: np.ndarray, r: float) -> bool:
    d = g - s
    dd = float(d @ d)
    u = 0.0 if dd == 0.0 else float(np.clip((c - s) @ d / dd, 0.0, 1.0))
    return float(np.linalg.norm(s + u * d - c)) < r


def shortest_path_around_cylinders(
    start: np.ndarray, goal: np.ndarray, cylinders: Sequence[Cylinder]
) -> float:
    """Exact shortest path length (m) from start to goal around vertical cylinders.

    Handles at most one cylinder blocking the straight xy segment: the path
    is then tangent, arc, tangent in xy with z linear in horizontal arc length
    (the cylinder and its tangent planes unroll to a plane). A blocking
    cylinder must span the z range of the path (going over or under is not
    handled). Pass inflated cylinders for the bound a vehicle can achieve.
    """
    s = np.asarray(start, dtype=float)
    g = np.asarray(goal, dtype=float)
    dz = float(g[2] - s[2])
    blocking = []
    for cyl in cylinders:
        c = np.asarray(cyl.center, dtype=float)
        for point, name in ((s, "start"), (g, "goal")):
            if np.linalg.norm(point[:2] - c) < cyl.radius:
                raise ValueError(f"{name} {point.tolist()} is inside cylinder {cyl}")
        if _segment_blocked_xy(s[:2], g[:2], c, cyl.radius):
            lo, hi = min(s[2], g[2]), max(s[2], g[2])
            if lo < cyl.base or hi > cyl.base + cyl.height:
                raise ValueError(
                    f"cylinder {cyl} does not span the path's z range "
                    f"[{lo}, {hi}]: going over or under is not handled"
                )
            blocking.append(cyl)
    if not blocking:
        return float(np.linalg.norm(g - s))
    if len(blocking) > 1:
        raise ValueError(f"{len(blocking)} cylinders block the path; only one is handled")
    cyl = blocking[0]
    c = np.asarray(cyl.center, dtype=float)
    a, b = s[:2] - c, g[:2] - c
    d1, d2, r = float(np.linalg.norm(a)), float(np.linalg.norm(b)), cyl.radius
    gamma = float(np.arccos(np.clip(a @ b / (d1 * d2), -1.0, 1.0)))
    arc = gamma - np.arccos(r / d1) - np.arccos(r / d2)
    xy = np.sqrt(d1 * d1 - r * r) + np.sqrt(d2 * d2 - r * r) + r * max(arc, 0.0)
    return float(np.hypot(xy, dz))


def from_payload(obstacle: ObstaclePayload) -> Obstacle:
    """The planner geometry of a shared-picture obstacle (as it stands at its sample time)."""
    x, y, z = obstacle.centre
    if obstacle.kind == "cylinder":
        return Cylinder(center=(x, y), radius=obstacle.radius, base=z, height=obstacle.height)
    if obstacle.kind == "sphere":
        return Sphere(center=(x, y, z), radius=obstacle.radius)
    return Box(center=(x, y, z), half_sizes=obstacle.half_extents)
