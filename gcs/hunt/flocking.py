"""Baseline: flocking-navigated hunting with adaptive-height downwash avoidance (refs [1], [2]).

A *reconstruction* from the published description (the seed paper's section 1
and the project's REFERENCE-ALGORITHMS.md): Chen's thesis text was not found,
so the gains, the shape of the repulsion and the way ``h_ij`` is chosen are
our own choices, not hers.

Per hunter ``i`` (position ``q_i``, velocity ``p_i``, vertex ``g_i``):

``u_i = -c1 (q_i - g_i) - c2 p_i + u_rep_i + u_height_i``

- navigation: a linear spring to the vertex plus absolute velocity damping
  (``c2 = 2 sqrt(c1)`` is critically damped). From rest every hunter's error
  then decays with the same time profile, so all hunters cover the same
  *fraction* of their straight path at any time - the prediction below uses it.
- cylinder-shaped neighbour repulsion: a neighbour inside the cylinder of
  horizontal radius ``r_a`` and half-height ``h`` (the downwash column) pushes
  horizontally, ``c_rep (1 - d_xy / r_a) (1 - |dz| / h)`` away from it
  (antisymmetric; stacked exactly on top of each other, the lower index goes +x).
- adaptive height: for every pair the straight paths to the vertices are
  predicted (same progress fraction ``s`` in ``[0, s_max]`` for both, ``s_max``
  the fraction reachable at ``v_max`` within ``horizon`` seconds). If their
  closest horizontal approach ``d_min`` is within ``r_a`` while the vertical
  gap there is below ``h``, downwash is predicted and the pair wants a
  vertical gap ``h_ij = h_min + (h_max - h_min) (1 - d_min / r_a)``: the closer
  the crossing, the larger the gap. While the current gap is below ``h_ij``
  the upper hunter (upper at the predicted crossing; ties: lower index) is
  pushed up and the lower one down by ``k_h (h_ij - |dz|)``. The spring to the
  vertex opposes this, so the gap reached mid-crossing is a little below
  ``h_ij``; both vanish once the crossing is behind (then ``d_min`` is the
  current distance, outside ``r_a``).

Scope, as in the paper's comparison: **obstacles are ignored** (the method
has no obstacle term; ``step`` accepts and disregards them) and the target is
assumed static (a moving target is followed by its live vertex, but the
absolute damping ``-c2 p`` leaves a lag of ``c2 |v_T| / c1``). Vertices are
assigned once, at the first step (offline, as in the paper), by distance or
cosine (:func:`gcs.hunt.allocation.assign_vertices`).

Set-points: the law is a double-integrator acceleration command. It is
integrated into a smooth per-hunter reference ``(p_ref, v_ref)`` inside the
strategy (:class:`gcs.hunt.reference.ReferenceIntegrator`: semi-implicit Euler in sub-steps of at
most ``max_substep``, ``|u| <= a_max``, ``|v_ref| <= v_max``, clamped to the
arena) and each step sends ``(p_ref, v_ref, u)`` - position, velocity and
acceleration feed-forward - for the vehicle's position controller to track.
The law is evaluated on the reference states (the ideal point masses it was
designed for), which makes the output deterministic and smooth; a reference
that runs more than ``leash`` metres ahead of the measured vehicle is pulled
back to ``leash`` from it. Yaw points at the target.

The reference integrator and the common strategy frame live in
:mod:`gcs.hunt.reference`, shared with the sliding-mode baseline.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gcs.hunt.obstacles import Obstacle
from gcs.hunt.reference import ReferenceStrategy
from gcs.hunt.strategy import HunterState, Setpoint, TargetState


@dataclass(frozen=True)
class FlockingParams:
    """Gains of :class:`FlockingStrategy` (distances m, accelerations m/s^2, times s).

    Every field may be overridden from ``scenario.strategy.params``.
    """

    c1: float = 1.0  # 1/s^2: spring to the vertex
    c2: float = 2.0  # 1/s: absolute velocity damping (2 sqrt(c1): critically damped)
    r_a: float = 1.0  # horizontal radius of the neighbour / downwash cylinder
    h: float = 2.5  # vertical reach of the cylinder (downwash depth)
    c_rep: float = 3.0  # peak horizontal repulsion inside the cylinder
    h_min: float = 0.2  # smallest adaptive height separation
    h_max: float = 1.16  # largest adaptive height separation
    k_h: float = 4.0  # 1/s^2: vertical separation gain towards h_ij
    horizon: float = 5.0  # crossing-prediction horizon, at v_max
    assignment_cost: str = "distance"  # "distance" or "cosine", used once at the start
    leash: float = 1.5  # reference kept within this of the measured vehicle
    max_substep: float = 0.02  # integration sub-step of the reference

    def __post_init__(self) -> None:
        if min(self.c1, self.r_a, self.h, self.horizon, self.leash, self.max_substep) <= 0.0:
            raise ValueError("c1, r_a, h, horizon, leash and max_substep must be positive")
        if min(self.c2, self.c_rep, self.k_h) < 0.0:
            raise ValueError("c2, c_rep and k_h must be non-negative")
        if not 0.0 <= self.h_min <= self.h_max:
            raise ValueError("need 0 <= h_min <= h_max")
        if self.assignment_cost not in ("distance", "cosine"):
            raise ValueError(f"assignment_cost must be 'distance' or 'cosine', "
                             f"got {self.assignment_cost!r}")


def predict_crossings(q: np.ndarray, goals: np.ndarray, params: FlockingParams,
                      v_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Predicted downwash crossings of the straight paths ``q -> goals`` (n, 3).

    Returns ``(h_ij, dz_star)`` (n, n): the wanted vertical gap (0 where no
    downwash is predicted) and the signed vertical gap ``z_j - z_i`` at the
    closest horizontal approach.
    """
    n = q.shape[0]
    d0 = q[None, :, :] - q[:, None, :]  # [i, j] = q_j - q_i
    d1 = goals[None, :, :] - goals[:, None, :]
    remaining = np.linalg.norm(goals - q, axis=1)
    longest = np.maximum(remaining[:, None], remaining[None, :])
    s_max = np.minimum(1.0, params.horizon * v_max / np.maximum(longest, 1e-9))
    dd = d1[..., :2] - d0[..., :2]
    den = np.sum(dd * dd, axis=-1)
    s = np.where(den > 1e-12, -np.sum(d0[..., :2] * dd, axis=-1) / np.maximum(den, 1e-12),
                 0.0)
    s = np.clip(s, 0.0, s_max)
    rel = d0 + s[..., None] * (d1 - d0)
    d_min = np.hypot(rel[..., 0], rel[..., 1])
    dz_star = rel[..., 2]
    predicted = (d_min < params.r_a) & (np.abs(dz_star) < params.h) & ~np.eye(n, dtype=bool)
    severity = np.clip(1.0 - d_min / params.r_a, 0.0, 1.0)
    h_ij = np.where(predicted, params.h_min + (params.h_max - params.h_min) * severity, 0.0)
    return h_ij, dz_star


def flocking_accel(q: np.ndarray, v: np.ndarray, goals: np.ndarray, params: FlockingParams,
                   v_max: float = 5.0) -> np.ndarray:
    """The flocking law for all hunters: positions, velocities, vertices (n, 3) -> u (n, 3)."""
    q = np.asarray(q, dtype=float).reshape(-1, 3)
    v = np.asarray(v, dtype=float).reshape(-1, 3)
    goals = np.asarray(goals, dtype=float).reshape(-1, 3)
    n = q.shape[0]
    u = -params.c1 * (q - goals) - params.c2 * v
    if n < 2:
        return u
    dq = q[None, :, :] - q[:, None, :]  # [i, j] = q_j - q_i
    dxy = dq[..., :2]
    dist_xy = np.hypot(dxy[..., 0], dxy[..., 1])
    gap = dq[..., 2]
    off = ~np.eye(n, dtype=bool)
    # cylinder repulsion, horizontal, away from the neighbour
    inside = off & (dist_xy < params.r_a) & (np.abs(gap) < params.h)
    weight = np.where(inside, params.c_rep * (1.0 - dist_xy / params.r_a)
                      * (1.0 - np.abs(gap) / params.h), 0.0)
    lower_index = np.triu(np.ones((n, n), dtype=bool), 1)  # [i, j]: i < j
    tie = np.zeros_like(dxy)
    tie[..., 0] = np.where(lower_index, -1.0, 1.0)  # "towards j" for a stacked pair
    direction = np.where((dist_xy > 1e-6)[..., None],
                         dxy / np.maximum(dist_xy, 1e-6)[..., None], tie)
    u[:, :2] -= np.einsum("ij,ijk->ik", weight, direction)
    # adaptive height separation from the crossing prediction
    h_ij, dz_star = predict_crossings(q, goals, params, v_max)
    shortfall = np.where(off, np.maximum(h_ij - np.abs(gap), 0.0), 0.0)
    # +1 where j is to be above i
    j_above = np.where(np.abs(dz_star) > 1e-3, np.sign(dz_star),
                       np.where(np.abs(gap) > 1e-3, np.sign(gap),
                                np.where(lower_index, -1.0, 1.0)))
    u[:, 2] -= params.k_h * np.sum(shortfall * j_above, axis=1)
    return u


class FlockingStrategy(ReferenceStrategy):
    """Flocking-navigated hunting (reconstruction of Chen, refs [1], [2]); see the module doc."""

    name = "flocking"
    default_params = FlockingParams

    def step(self, t: float, hunters: Sequence[HunterState], target: TargetState,
             obstacles: Sequence[Obstacle]) -> list[Setpoint]:
        del obstacles  # the flocking baseline has no obstacle term (paper: obstacle-free)
        if not hunters:
            return []
        self._assign_once(hunters, target)
        goals = target.position[None, :] + self._offsets
        params, v_max = self.params, self.limits.v_max

        def law(p: np.ndarray, v: np.ndarray, tau: float) -> np.ndarray:
            return flocking_accel(p, v, goals, params, v_max)

        return self._follow(t, hunters, target, law)
