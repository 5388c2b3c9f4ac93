"""PSO path planner (paper section 2.2, Algorithm 1, eq. 3-6), batched over hunters.

Decision variables per hunter: ``n`` intermediate 3-D waypoints. The path is
the not-a-knot cubic spline through start, waypoints and goal at parameters
``linspace(0, 1, n + 2)``, sampled at ``M`` points. The spline is linear in
its knots, so ``samples = B @ knots`` with a fixed ``M x (n + 2)`` basis ``B``
(:func:`spline_basis`, cached). The swarms of all hunters are evaluated with a
single matrix product per iteration; internally the particles are laid out
as ``(n, 3, hunters, particles)`` so that product is one GEMM and the cost
terms run on contiguous per-coordinate slabs.

Cost: ``L * (1 + beta * violation)`` (the classic MATLAB form), not the
paper's additive ``L + beta * violation``. Reason: ``violation`` is a *mean*
over samples, so ``L * violation ~ integral of penetration ds`` (samples are
roughly evenly spaced in arc length): the multiplicative form penalises how
many metres of path lie how deep inside an obstacle, independently of the
total path length, whereas the additive form dilutes the same intrusion on a
long path. ``violation`` (eq. 6) is the sum over obstacles of the mean over
samples of ``max(1 - d/r, 0)`` on obstacles inflated by the vehicle radius
plus a margin (defaults 0.25 m + 0.25 m), see :mod:`gcs.hunt.obstacles`.

Update: Clerc's constriction (w = 0.7298, c1 = c2 = 1.49618), velocity clamp
at a fraction of the search box per axis, positions clipped to the search
box (start/goal bounding box plus a margin, intersected with the arena) with
the velocity component zeroed at a wall. One particle per hunter is seeded
with the straight line and four with detours off it (a half-sine bump of 0.75 x the initial
spread to either side, level and vertical), so the swarm starts on both sides of an obstacle
across the line: in clutter it converges in 15-25 % fewer iterations (bench_planning: 32 / 39
/ 45 / 51 -> 26 / 32 / 35 / 47 for 4 / 8 / 20 / 64 hunters), with the same lengths. Early
stop once every hunter's best is feasible and has improved by less than ``tol`` for
``patience`` iterations; a hunter that gets there before the others leaves the swarm (the
arrays shrink), so late iterations cost only the hunters still searching.

Exact shortcut: when a hunter's straight line is feasible it is the global
optimum of this cost (``L >= |goal - start|`` and ``violation >= 0``), so that
hunter is not optimised at all (``skip_feasible_straight``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicSpline

from gcs.hunt.obstacles import (
    DEFAULT_MARGIN,
    Cylinder,
    Obstacle,
    Sphere,
    inflate_all,
    penetration,
)
from protocol.constants import VEHICLE_RADIUS_M

DETOUR_SPREAD = 0.75  # the seeded detours' bump, in initial spreads (module docstring)


@lru_cache(maxsize=32)
def _basis(n_waypoints: int, n_samples: int) -> np.ndarray:
    knots = np.linspace(0.0, 1.0, n_waypoints + 2)
    s = np.linspace(0.0, 1.0, n_samples)
    basis = CubicSpline(knots, np.eye(n_waypoints + 2), axis=0, bc_type="not-a-knot")(s)
    basis.setflags(write=False)
    return basis


def spline_basis(n_waypoints: int, n_samples: int = 100) -> np.ndarray:
    """Basis (n_samples, n_waypoints + 2): ``samples = basis @ knots`` (read-only, cached).

    Knots are start, the waypoints and goal at ``linspace(0, 1, n + 2)``;
    columns are the not-a-knot cubic spline of each unit knot vector.
    """
    if n_waypoints < 1 or n_samples < 2:
        raise ValueError(f"need n_waypoints >= 1 and n_samples >= 2, got "
                         f"{n_waypoints} and {n_samples}")
    return _basis(int(n_waypoints), int(n_samples))


@dataclass(frozen=True)
class PSOParams:
    """PSO settings. Defaults meet the accuracy tests and run in a few ms for 4 hunters.

    A field's ``metadata`` is its range for a scenario's ``strategy.params`` table
    (:func:`gcs.hunt.reference.params_from_mapping`); ``__post_init__`` checks the same
    ranges for a config built in code.
    """

    n_waypoints: int = field(default=3, metadata={"ge": 1})
    n_samples: int = field(default=100, metadata={"ge": 2})
    # 45 plans Fig. 6's detour 0.2 % shorter (300 seeds, 1.0099 -> 1.0083 x its optimum) but
    # 20 hunters in clutter cost 42 -> 55 ms (bench_planning); the flights do not tell them apart
    n_particles: int = field(default=30, metadata={"ge": 2})
    max_iter: int = field(default=120, metadata={"ge": 0})
    w: float = 0.7298  # Clerc's constriction factor as inertia
    c1: float = field(default=1.49618, metadata={"ge": 0.0})
    c2: float = field(default=1.49618, metadata={"ge": 0.0})
    # penalty weight in L * (1 + beta * violation)
    beta: float = field(default=100.0, metadata={"ge": 0.0})
    # velocity clamp, fraction of the search box per axis
    vel_frac: float = field(default=0.2, metadata={"gt": 0.0})
    # m, search box = start/goal bounding box + this
    bound_margin: float = field(default=2.0, metadata={"ge": 0.0})
    # initial waypoint spread, fraction of |goal - start|
    init_spread: float = field(default=0.2, metadata={"ge": 0.0})
    min_init_spread: float = field(default=0.5, metadata={"ge": 0.0})  # m, floor of that spread
    # m, improvement below this stalls: 1 cm (1 mm ran ~30 more iterations for ~0.3 mm of
    # path per hunter, bench_planning: 20 hunters in clutter 47 -> 32 ms, +0.03 % length)
    tol: float = field(default=1e-2, metadata={"ge": 0.0})
    # stalled iterations (with a feasible best) before stopping
    patience: int = field(default=10, metadata={"ge": 1})
    # m, obstacle inflation
    vehicle_radius: float = field(default=VEHICLE_RADIUS_M, metadata={"ge": 0.0})
    # m, extra obstacle inflation
    safety_margin: float = field(default=DEFAULT_MARGIN, metadata={"ge": 0.0})
    seed_straight: bool = True
    skip_feasible_straight: bool = True

    def __post_init__(self) -> None:
        if self.n_particles < 2 or self.max_iter < 0 or self.patience < 1:
            raise ValueError("need n_particles >= 2, max_iter >= 0 and patience >= 1")
        if self.vehicle_radius < 0.0 or self.safety_margin < 0.0:
            raise ValueError("vehicle_radius and safety_margin must be non-negative")


DEFAULT_PSO = PSOParams()


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """One hunter's plan: samples (M, 3), waypoints (n, 3), polyline length, violation."""

    points: np.ndarray
    waypoints: np.ndarray
    length: float
    violation: float

    @property
    def feasible(self) -> bool:
        return self.violation == 0.0


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Paths of all hunters (in input order) and the PSO iterations run."""

    paths: tuple[PlannedPath, ...]
    iterations: int

    @property
    def total_length(self) -> float:
        return float(sum(p.length for p in self.paths))


def _aabb(obstacle: Obstacle) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounding box (lower (3,), upper (3,)) of an obstacle."""
    if isinstance(obstacle, Cylinder):
        cx, cy = obstacle.center
        r = obstacle.radius
        return (np.array([cx - r, cy - r, obstacle.base]),
                np.array([cx + r, cy + r, obstacle.base + obstacle.height]))
    c = np.asarray(obstacle.center, dtype=float)
    half = np.full(3, obstacle.radius) if isinstance(obstacle, Sphere) else np.asarray(
        obstacle.half_sizes, dtype=float)
    return c - half, c + half


def _penetration_xyz(obstacle: Obstacle, x: np.ndarray, y: np.ndarray,
                     z: np.ndarray) -> np.ndarray:
    """:func:`gcs.hunt.obstacles.penetration` on separate coordinate arrays (contiguous
    slabs instead of a strided (..., 3) view)."""
    if isinstance(obstacle, Cylinder):
        dx = x - obstacle.center[0]
        dy = y - obstacle.center[1]
        rel = np.sqrt(dx * dx + dy * dy)
        rel *= -1.0 / obstacle.radius
        rel += 1.0
        np.maximum(rel, 0.0, out=rel)
        rel *= (z >= obstacle.base) & (z <= obstacle.base + obstacle.height)
        return rel
    if isinstance(obstacle, Sphere):
        cx, cy, cz = obstacle.center
        dx, dy, dz = x - cx, y - cy, z - cz
        d = np.sqrt(dx * dx + dy * dy + dz * dz)
        d *= -1.0 / obstacle.radius
        d += 1.0
        return np.maximum(d, 0.0, out=d)
    cx, cy, cz = obstacle.center
    hx, hy, hz = obstacle.half_sizes
    rel = np.maximum(np.maximum(np.abs(x - cx) / hx, np.abs(y - cy) / hy), np.abs(z - cz) / hz)
    rel *= -1.0
    rel += 1.0
    return np.maximum(rel, 0.0, out=rel)


def _evaluate(
    x: np.ndarray,
    inner: np.ndarray,
    fixed: np.ndarray,
    obstacles: Sequence[Obstacle],
    beta: float,
    boxes: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cost, length, violation (H, P) for particles x (n, 3, H, P).

    Each obstacle's penetration is computed only for the hunters whose samples' bounding
    box meets the obstacle's (``boxes``: the obstacles' bounding boxes, from
    :func:`_aabb`): elsewhere it is exactly zero, so the result is the same."""
    n = x.shape[0]
    m = inner.shape[0]
    pts = (inner @ x.reshape(n, -1)).reshape((m, *x.shape[1:]))
    pts += fixed
    d = pts[1:] - pts[:-1]
    d *= d
    seg = d[:, 0] + d[:, 1] + d[:, 2]
    np.sqrt(seg, out=seg)
    length = seg.sum(axis=0)
    viol = np.zeros_like(length)
    if obstacles:
        if boxes is None:
            boxes = [_aabb(o) for o in obstacles]
        lo = pts.min(axis=0).min(axis=-1)  # (3, H): each hunter's samples, all particles
        hi = pts.max(axis=0).max(axis=-1)
        n_h = pts.shape[2]
        for obstacle, (o_lo, o_hi) in zip(obstacles, boxes, strict=True):
            near = np.all((lo <= o_hi[:, None]) & (hi >= o_lo[:, None]), axis=0)
            if not near.any():
                continue
            if near.all():
                sub = pts
                pen = _penetration_xyz(obstacle, sub[:, 0], sub[:, 1], sub[:, 2])
                viol += pen.mean(axis=0)
            else:
                idx = np.flatnonzero(near)
                sub = pts[:, :, idx, :] if idx.size < n_h else pts
                pen = _penetration_xyz(obstacle, sub[:, 0], sub[:, 1], sub[:, 2])
                viol[idx] += pen.mean(axis=0)
    return length * (1.0 + beta * viol), length, viol


def _sample(basis: np.ndarray, start: np.ndarray, wps: np.ndarray, goal: np.ndarray) -> np.ndarray:
    return basis @ np.vstack([start[None], wps, goal[None]])


def _path_values(basis: np.ndarray, starts: np.ndarray, wps: np.ndarray, goals: np.ndarray,
                 obstacles: Sequence[Obstacle]) -> list[PlannedPath]:
    """The paths of all hunters at once: starts, goals (H, 3), waypoints (H, n, 3)."""
    knots = np.concatenate([starts[:, None, :], wps, goals[:, None, :]], axis=1)
    pts = np.einsum("mk,hkc->hmc", basis, knots)  # (H, M, 3)
    lengths = np.linalg.norm(np.diff(pts, axis=1), axis=2).sum(axis=1)
    viol = np.zeros(len(pts))
    for o in obstacles:
        viol += penetration(o, pts).mean(axis=1)
    out = []
    for h in range(len(pts)):
        pts_h, wps_h = pts[h].copy(), wps[h].copy()
        pts_h.setflags(write=False)
        wps_h.setflags(write=False)
        out.append(PlannedPath(points=pts_h, waypoints=wps_h, length=float(lengths[h]),
                               violation=float(viol[h])))
    return out


def plan_paths(
    starts: np.ndarray,
    goals: np.ndarray,
    obstacles: Sequence[Obstacle],
    rng: np.random.Generator,
    params: PSOParams = DEFAULT_PSO,
    arena: tuple[np.ndarray, np.ndarray] | None = None,
) -> PlanResult:
    """Plan a path for every hunter from ``starts`` (H, 3) to ``goals`` (H, 3).

    ``obstacles`` are the real (uninflated) obstacles; they are inflated here
    by ``params.vehicle_radius + params.safety_margin``. ``arena`` optionally
    bounds the search box as ``(lower (3,), upper (3,))``. Randomness comes
    only from ``rng``.
    """
    starts = np.asarray(starts, dtype=float).reshape(-1, 3)
    goals = np.asarray(goals, dtype=float).reshape(-1, 3)
    if starts.shape != goals.shape:
        raise ValueError(f"starts {starts.shape} and goals {goals.shape} differ")
    n_h = starts.shape[0]
    n_w = params.n_waypoints
    basis = spline_basis(n_w, params.n_samples)
    obs = inflate_all(obstacles, params.vehicle_radius, params.safety_margin)

    frac = np.linspace(0.0, 1.0, n_w + 2)[1:-1]
    straight = starts[:, None, :] + frac[None, :, None] * (goals - starts)[:, None, :]  # (H,n,3)

    if params.skip_feasible_straight:
        paths = _path_values(basis, starts, straight, goals, obs)
        active = np.array([not sp.feasible for sp in paths], dtype=bool)
    else:
        paths = []
        active = np.ones(n_h, dtype=bool)
    idx = np.flatnonzero(active)
    iterations = 0
    if idx.size:
        optimised, iterations = _optimise(
            starts[idx], goals[idx], straight[idx], basis, obs, rng, params, arena
        )
        found = _path_values(basis, starts[idx], optimised, goals[idx], obs)
        if not paths:
            paths = found
        else:
            for k, h in enumerate(idx):
                paths[int(h)] = found[k]
    return PlanResult(paths=tuple(paths), iterations=iterations)


def _optimise(
    starts: np.ndarray,
    goals: np.ndarray,
    straight: np.ndarray,
    basis: np.ndarray,
    obs: Sequence[Obstacle],
    rng: np.random.Generator,
    params: PSOParams,
    arena: tuple[np.ndarray, np.ndarray] | None,
) -> tuple[np.ndarray, int]:
    """Run the batched swarm; returns best waypoints (H, n, 3) and the iterations."""
    n_h = starts.shape[0]
    n_w, p = params.n_waypoints, params.n_particles
    inner = np.ascontiguousarray(basis[:, 1:-1])
    # fixed part of every path: B[:, 0] start + B[:, -1] goal, shape (M, 3, H, 1)
    fixed = (basis[:, 0, None, None] * starts.T[None] + basis[:, -1, None, None] * goals.T[None])
    fixed = fixed[..., None]

    lo = np.minimum(starts, goals) - params.bound_margin  # (H, 3)
    hi = np.maximum(starts, goals) + params.bound_margin
    if arena is not None:
        a_lo, a_hi = (np.asarray(a, dtype=float).reshape(3) for a in arena)
        lo = np.clip(lo, a_lo, a_hi)
        hi = np.clip(hi, a_lo, a_hi)
    lo_b = lo.T[None, :, :, None]  # (1, 3, H, 1)
    hi_b = hi.T[None, :, :, None]
    v_max = params.vel_frac * (hi_b - lo_b)

    dist = np.linalg.norm(goals - starts, axis=1)
    spread = np.maximum(params.init_spread * dist, params.min_init_spread)  # (H,)
    centre = np.transpose(straight, (1, 2, 0))[..., None]  # (n, 3, H, 1)
    x = centre + rng.standard_normal((n_w, 3, n_h, p)) * spread[None, None, :, None]
    if params.seed_straight:
        x[..., 0] = centre[..., 0]
        # and detours to either side of it, level (round a pillar) and vertical (over a box)
        d = (goals - starts) / np.maximum(dist, 1e-9)[:, None]  # (H, 3)
        side = np.cross(d, [0.0, 0.0, 1.0])
        norm = np.linalg.norm(side, axis=1, keepdims=True)
        side = np.where(norm > 1e-6, side / np.maximum(norm, 1e-9), [1.0, 0.0, 0.0])
        up = np.cross(side, d)
        bump = np.sin(np.pi * np.linspace(0.0, 1.0, n_w + 2)[1:-1])  # (n,)
        offsets = [s * axis for axis in (side, up) for s in (1.0, -1.0)]
        for k, off in enumerate(offsets[: p - 1], start=1):
            off = DETOUR_SPREAD * spread[:, None] * off  # (H, 3)
            x[..., k] = centre[..., 0] + bump[:, None, None] * off.T[None]
    np.clip(x, lo_b, hi_b, out=x)
    v = np.zeros_like(x)

    boxes = [_aabb(o) for o in obs]
    cost, _, viol = _evaluate(x, inner, fixed, obs, params.beta, boxes)
    pbest, pbest_cost, pbest_viol = x.copy(), cost.copy(), viol.copy()
    g = np.argmin(pbest_cost, axis=1)  # (H,)
    hr = np.arange(n_h)
    gbest_cost, gbest_viol = pbest_cost[hr, g], pbest_viol[hr, g]
    gbest = pbest[:, :, hr, g]  # (n, 3, H)
    stall = np.zeros(n_h, dtype=int)

    # a hunter whose best is feasible and stalled is done: its best is kept and it leaves
    # the swarm (the arrays shrink), so the last iterations cost only the hard hunters
    result = np.empty_like(gbest)
    alive = np.arange(n_h)
    iterations = 0
    for _ in range(params.max_iter):
        iterations += 1
        r1 = rng.random(x.shape)
        r2 = rng.random(x.shape)
        v *= params.w
        v += params.c1 * r1 * (pbest - x)
        v += params.c2 * r2 * (gbest[..., None] - x)
        np.clip(v, -v_max, v_max, out=v)
        x += v
        wall = (x < lo_b) | (x > hi_b)
        np.clip(x, lo_b, hi_b, out=x)
        v[wall] = 0.0

        cost, _, viol = _evaluate(x, inner, fixed, obs, params.beta, boxes)
        better = cost < pbest_cost
        pbest_cost = np.where(better, cost, pbest_cost)
        pbest_viol = np.where(better, viol, pbest_viol)
        pbest = np.where(better[None, None], x, pbest)

        g = np.argmin(pbest_cost, axis=1)
        new_cost = pbest_cost[hr, g]
        improved = gbest_cost - new_cost > params.tol
        stall = np.where(improved, 0, stall + 1)
        gbest_cost, gbest_viol = new_cost, pbest_viol[hr, g]
        gbest = pbest[:, :, hr, g]
        done = (gbest_viol == 0.0) & (stall >= params.patience)
        if done.all():
            break
        if done.any():
            result[:, :, alive[done]] = gbest[:, :, done]
            keep = ~done
            alive = alive[keep]
            x, v, pbest = x[:, :, keep], v[:, :, keep], pbest[:, :, keep]
            pbest_cost, pbest_viol = pbest_cost[keep], pbest_viol[keep]
            gbest, gbest_cost, gbest_viol = gbest[:, :, keep], gbest_cost[keep], gbest_viol[keep]
            stall, fixed = stall[keep], fixed[:, :, keep]
            lo_b, hi_b, v_max = lo_b[:, :, keep], hi_b[:, :, keep], v_max[:, :, keep]
            hr = np.arange(alive.size)
    result[:, :, alive] = gbest
    return np.transpose(result, (2, 0, 1)).copy(), iterations


def plan_path(
    start: np.ndarray,
    goal: np.ndarray,
    obstacles: Sequence[Obstacle],
    rng: np.random.Generator,
    params: PSOParams = DEFAULT_PSO,
    arena: tuple[np.ndarray, np.ndarray] | None = None,
) -> PlannedPath:
    """Single-hunter convenience wrapper around :func:`plan_paths`."""
    result = plan_paths(np.asarray(start)[None], np.asarray(goal)[None], obstacles, rng,
                        params, arena)
    return result.paths[0]
