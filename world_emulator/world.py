"""The simulated world, pure: how the target moves and how obstacles move.

Targets (all ENU, SI):

- ``StaticTarget(position)``
- ``CircleTarget(centre, radius, speed, phase, direction)``: a horizontal circle at constant
  speed (the paper's Fig. 7: centre (0, 0, 8), radius 4 m, 0.1 m/s); direction +1 is
  counter-clockwise seen from above.
- ``WaypointLoopTarget(waypoints, speed)``: straight lines through the waypoints and back to
  the first, at constant speed.
- ``EvasiveTarget(start, max_speed, bounds, ...)``: flees the nearest hunter at ``max_speed``
  (within ``alert_radius``), sliding along the arena's walls, never leaving the bounds.

Every motion has ``start() -> TargetState`` and ``advance(state, t, hunters) -> TargetState``
(``t`` the new absolute simulation time, ``hunters`` an (N, 3) array of hunter positions).
The analytic ones also have ``state_at(t)`` and ignore the state and the hunters.

Obstacles move in straight lines at their velocity and bounce (elastically) inside the
arena bounds: ``obstacle_at(obstacle, t, bounds)``, exact for any ``t``.

``WorldDescription`` is the world a world process runs; ``from_dict`` reads a world file's
table through :mod:`world_emulator.schema` (the file schema, pydantic), which the scenario
loader composes.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from protocol.payloads import Obstacle, Vec3

_EPS = 1e-9


class WorldError(ValueError):
    """A world description that cannot be run. ``str()`` is one line
    ``"[<source>: ]<key>: <problem>"``; ``key`` is a dotted path from the world's root with
    ``[i]`` for list items (``obstacles[1].kind``)."""

    def __init__(self, key: str, problem: str, source: str | None = None) -> None:
        self.key = key
        self.problem = problem
        self.source = source
        text = f"{key}: {problem}" if source is None else f"{source}: {key}: {problem}"
        super().__init__(text.replace("\n", " "))


def _vec3(value: Any, name: str) -> Vec3:
    """``value`` as 3 floats (the models' invariant; files are checked by the schema)."""
    items = tuple(float(v) for v in value)
    if len(items) != 3 or not all(math.isfinite(v) for v in items):
        raise WorldError(name, f"expected 3 finite numbers, got {value!r}")
    return items  # len() == 3 narrows it to a Vec3


def _positive(value: float, name: str, *, zero: bool = False) -> None:
    if not (value >= 0.0 if zero else value > 0.0):
        raise WorldError(name, f"must be {'>=' if zero else '>'} 0, got {value!r}")


@dataclass(frozen=True)
class Bounds:
    """The arena: an axis-aligned box from ``lower`` to ``upper`` (m, ENU)."""

    lower: Vec3 = (-50.0, -50.0, 0.0)
    upper: Vec3 = (50.0, 50.0, 50.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "lower", _vec3(self.lower, "bounds.lower"))
        object.__setattr__(self, "upper", _vec3(self.upper, "bounds.upper"))
        for i in range(3):
            if not self.lower[i] < self.upper[i]:
                raise WorldError("bounds", f"lower {self.lower} must be below upper {self.upper}")

    def contains(self, point: ArrayLike, margin: float = 0.0) -> bool:
        p = np.asarray(point, dtype=float)
        lo = np.asarray(self.lower) + margin
        hi = np.asarray(self.upper) - margin
        return bool(np.all(p >= lo - _EPS) and np.all(p <= hi + _EPS))

    def clamp(self, point: ArrayLike) -> np.ndarray:
        return np.clip(np.asarray(point, dtype=float), self.lower, self.upper)

    @property
    def centre(self) -> Vec3:
        return tuple((a + b) / 2.0 for a, b in zip(self.lower, self.upper, strict=True))  # type: ignore[return-value]


@dataclass(frozen=True)
class TargetState:
    """The target at simulation time ``t``: position (m) and velocity (m/s), ENU."""

    t: float
    position: Vec3
    velocity: Vec3 = (0.0, 0.0, 0.0)


class TargetMotion(Protocol):
    """How a target moves: its ``start`` state and ``advance`` to time ``t``."""

    def start(self) -> TargetState: ...

    def advance(
        self, state: TargetState, t: float, hunters: ArrayLike | None = None
    ) -> TargetState: ...


class _Analytic:
    """A motion given in closed form by ``state_at(t)``."""

    def state_at(self, t: float) -> TargetState:  # pragma: no cover - overridden
        raise NotImplementedError

    def start(self) -> TargetState:
        return self.state_at(0.0)

    def advance(
        self, state: TargetState, t: float, hunters: ArrayLike | None = None
    ) -> TargetState:
        return self.state_at(t)


@dataclass(frozen=True)
class StaticTarget(_Analytic):
    """A target that stays at ``position``."""

    position: Vec3

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec3(self.position, "target.position"))

    def state_at(self, t: float) -> TargetState:
        return TargetState(t, self.position)


@dataclass(frozen=True)
class CircleTarget(_Analytic):
    """A horizontal circle: angle(t) = phase + direction * speed / radius * t."""

    centre: Vec3
    radius: float
    speed: float
    phase: float = 0.0
    direction: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _vec3(self.centre, "target.centre"))
        _positive(self.radius, "target.radius")
        _positive(self.speed, "target.speed", zero=True)
        if self.direction not in (1, -1):
            raise WorldError("target.direction", f"must be 1 or -1, got {self.direction!r}")

    def state_at(self, t: float) -> TargetState:
        omega = self.direction * self.speed / self.radius
        angle = self.phase + omega * t
        c, s = math.cos(angle), math.sin(angle)
        cx, cy, cz = self.centre
        position = (cx + self.radius * c, cy + self.radius * s, cz)
        velocity = (-self.radius * omega * s, self.radius * omega * c, 0.0)
        return TargetState(t, position, velocity)


@dataclass(frozen=True)
class WaypointLoopTarget(_Analytic):
    """Straight lines through the waypoints, back to the first, forever, at ``speed``."""

    waypoints: tuple[Vec3, ...]
    speed: float
    _legs: tuple[tuple[Vec3, Vec3, float], ...] = field(init=False, repr=False, compare=False)
    _starts: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not len(self.waypoints):
            raise WorldError("target.waypoints", "expected a list of at least one point")
        points = tuple(_vec3(p, f"target.waypoints[{i}]") for i, p in enumerate(self.waypoints))
        object.__setattr__(self, "waypoints", points)
        _positive(self.speed, "target.speed")
        # the loop's legs, without zero-length ones
        legs: list[tuple[Vec3, Vec3, float]] = []
        for i, a in enumerate(points):
            b = points[(i + 1) % len(points)]
            length = math.dist(a, b)
            if length > _EPS:
                legs.append((a, b, length))
        starts = [0.0]
        for _, _, length in legs:
            starts.append(starts[-1] + length)
        object.__setattr__(self, "_legs", tuple(legs))
        object.__setattr__(self, "_starts", tuple(starts))

    @property
    def loop_length(self) -> float:
        return self._starts[-1]

    def state_at(self, t: float) -> TargetState:
        legs = self._legs
        if not legs:
            return TargetState(t, self.waypoints[0])
        starts = self._starts
        s = math.fmod(self.speed * t, self.loop_length)
        if s < 0.0:
            s += self.loop_length
        i = min(bisect.bisect_right(starts, s) - 1, len(legs) - 1)
        a, b, length = legs[i]
        f = (s - starts[i]) / length
        position = tuple(pa + (pb - pa) * f for pa, pb in zip(a, b, strict=True))
        velocity = tuple(self.speed * (pb - pa) / length for pa, pb in zip(a, b, strict=True))
        return TargetState(t, position, velocity)  # type: ignore[arg-type]


@dataclass(frozen=True)
class EvasiveTarget:
    """Flees the nearest hunter at up to ``max_speed``, inside ``bounds``.

    Each step: the direction away from the nearest hunter (horizontal only when ``planar``)
    if that hunter is within ``alert_radius``, else hold still; components that would push
    through a wall the target is at are dropped and the rest rescaled to ``max_speed`` (it
    slides along walls; cornered, it stops); the velocity change is limited by ``max_accel``;
    the position is clamped to the bounds. A hunter exactly on the target: flee towards the
    arena's centre (or east when already there).
    """

    start_position: Vec3
    max_speed: float
    bounds: Bounds
    alert_radius: float = math.inf
    max_accel: float = math.inf
    planar: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_position", _vec3(self.start_position, "target.start"))
        _positive(self.max_speed, "target.max_speed", zero=True)
        _positive(self.alert_radius, "target.alert_radius")
        _positive(self.max_accel, "target.max_accel")
        if not self.bounds.contains(self.start_position):
            raise WorldError("target.start", f"{self.start_position} is outside the bounds")

    def start(self) -> TargetState:
        return TargetState(0.0, self.start_position)

    def _flee_direction(self, p: np.ndarray, hunters: np.ndarray) -> np.ndarray:
        if hunters.size == 0:
            return np.zeros(3)
        offsets = p - hunters
        if self.planar:
            offsets[:, 2] = 0.0
        distances = np.linalg.norm(offsets, axis=1)
        i = int(np.argmin(distances))
        if distances[i] > self.alert_radius:
            return np.zeros(3)
        if distances[i] > _EPS:
            return offsets[i] / distances[i]
        towards = np.asarray(self.bounds.centre) - p
        if self.planar:
            towards[2] = 0.0
        norm = float(np.linalg.norm(towards))
        return towards / norm if norm > _EPS else np.array([1.0, 0.0, 0.0])

    def advance(
        self, state: TargetState, t: float, hunters: ArrayLike | None = None
    ) -> TargetState:
        dt = t - state.t
        p = np.asarray(state.position, dtype=float)
        if dt <= 0.0:
            return replace(state, t=t)
        h = np.zeros((0, 3)) if hunters is None else np.asarray(hunters, dtype=float).reshape(-1, 3)
        h = h[np.all(np.isfinite(h), axis=1)]
        direction = self._flee_direction(p, h)
        lo, hi = np.asarray(self.bounds.lower), np.asarray(self.bounds.upper)
        at_wall = 1e-6
        blocked = ((p - lo <= at_wall) & (direction < 0.0)) | (
            (hi - p <= at_wall) & (direction > 0.0)
        )
        direction = np.where(blocked, 0.0, direction)
        norm = float(np.linalg.norm(direction))
        desired = direction / norm * self.max_speed if norm > 1e-6 else np.zeros(3)
        previous = np.asarray(state.velocity, dtype=float)
        change = desired - previous
        limit = self.max_accel * dt
        change_norm = float(np.linalg.norm(change))
        if change_norm > limit:
            change *= limit / change_norm
        velocity = previous + change
        speed = float(np.linalg.norm(velocity))
        if speed > self.max_speed:
            velocity *= self.max_speed / speed
        position = np.clip(p + velocity * dt, lo, hi)
        velocity = (position - p) / dt
        return TargetState(t, _tuple3(position), _tuple3(velocity))


def _tuple3(a: np.ndarray) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))


# ---------------------------------------------------------------------------------------------
# obstacles


def _bounce(x0: float, v: float, lo: float, hi: float, t: float) -> tuple[float, float]:
    """Position and velocity at time t of a point bouncing between lo and hi (triangle wave)."""
    span = hi - lo
    if v == 0.0 or span <= 0.0:
        return x0, 0.0
    u = math.fmod(x0 - lo + v * t, 2.0 * span)
    if u < 0.0:
        u += 2.0 * span
    if u <= span:
        return lo + u, v
    return lo + 2.0 * span - u, -v


def obstacle_at(obstacle: Obstacle, t: float, bounds: Bounds) -> Obstacle:
    """A moving obstacle at simulation time ``t``: straight line from its state at ``obstacle.t``
    at its velocity, bouncing off the bounds (its bounding box stays inside). Static ones
    only get the new time. An axis on which it does not fit between the walls does not move."""
    if not obstacle.is_moving:
        return replace(obstacle, t=t)
    centre = obstacle.aabb_centre
    half = obstacle.aabb_half_size
    new_centre = []
    new_velocity = []
    for i in range(3):
        x, v = _bounce(
            centre[i],
            obstacle.velocity[i],
            bounds.lower[i] + half[i],
            bounds.upper[i] - half[i],
            t - obstacle.t,
        )
        new_centre.append(x)
        new_velocity.append(v)
    if obstacle.kind == "cylinder":
        new_centre[2] -= obstacle.height / 2.0
    (cx, cy, cz), (vx, vy, vz) = new_centre, new_velocity
    return replace(obstacle, centre=(cx, cy, cz), velocity=(vx, vy, vz), t=t)


# ---------------------------------------------------------------------------------------------
# the world description


@dataclass(frozen=True)
class WorldDescription:
    """What a world process runs: the arena bounds, one target, the obstacles (at t = 0).

    ``from_dict`` reads (JSON world files, TOML scenarios)::

        {"bounds": {"lower": [-10, -10, 0], "upper": [10, 10, 12]},
         "target": {"id": "0", "motion": "circle", "centre": [0, 0, 8], "radius": 4,
                    "speed": 0.1, "phase": 0, "direction": 1},
         "obstacles": [
            {"id": "pillar", "kind": "cylinder", "centre": [2.5, 2.5, 0], "radius": 0.5,
             "height": 10},
            {"id": "ball", "kind": "sphere", "centre": [0, 5, 4], "radius": 1,
             "velocity": [0.5, 0, 0]},
            {"id": "crate", "kind": "box", "centre": [-3, 0, 1], "half_extents": [1, 1, 1]}]}

    target motions: ``static`` (position), ``circle`` (centre, radius, speed, [phase],
    [direction]), ``waypoints`` (waypoints, speed), ``evasive`` (start, max_speed,
    [alert_radius], [max_accel], [planar]). A cylinder's centre is its base disc's centre;
    two numbers put the base on the ground. Unknown keys are errors (typos).
    """

    target: TargetMotion
    bounds: Bounds = Bounds()
    target_id: str = "0"
    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self) -> None:
        ids = [o.id for o in self.obstacles]
        duplicates = sorted({i for i in ids if ids.count(i) > 1})
        if duplicates:
            raise WorldError("obstacles", f"duplicate id(s) {', '.join(duplicates)}")

    @classmethod
    def from_dict(cls, d: Any) -> WorldDescription:
        """The world a JSON-shaped table describes (:mod:`world_emulator.schema`); raises
        WorldError naming the key."""
        from world_emulator.schema import parse_world  # the schema builds on these models

        return parse_world(d)

    def obstacles_at(self, t: float) -> tuple[Obstacle, ...]:
        return tuple(obstacle_at(o, t, self.bounds) for o in self.obstacles)


def max_speed_of(motion: TargetMotion) -> float:
    """The fastest the target can move (m/s): what a plausibility check on its samples
    may assume. Static 0, circle and waypoints their speed, evasive its max_speed."""
    if isinstance(motion, StaticTarget):
        return 0.0
    if isinstance(motion, CircleTarget | WaypointLoopTarget):
        return float(motion.speed)
    if isinstance(motion, EvasiveTarget):
        return float(motion.max_speed)
    return math.inf
