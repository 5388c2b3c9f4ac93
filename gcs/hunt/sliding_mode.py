"""Baseline: distributed sliding-mode encirclement (ref. [4], Song / Ge).

A *reconstruction*: the exact law of ref. [4] was not found. This is a
standard distributed sliding-mode controller for double integrators, with
the published ingredients (formation offsets around a moving target,
coupling to neighbours, obstacle avoidance by an artificial potential).

Per hunter ``i`` (reference position ``p_i``, velocity ``v_i``), with target
``p_T, v_T, a_T`` and the vertex offset ``delta_i`` assigned once at the start:

- error ``e_i = p_i - (p_T + delta_i)``, ``e_dot_i = v_i - v_T``;
- local surface ``sigma_i = e_dot_i + lambda e_i``; consensus-coupled surface
  ``s_i = sigma_i + gamma sum_j a_ij (sigma_i - sigma_j)`` over an all-to-all
  graph (``a_ij = 1``), i.e. ``s = (I + gamma L) sigma`` with ``L`` the graph
  Laplacian (positive definite ``I + gamma L``, so ``s = 0`` iff ``sigma = 0``);
- control ``u_i = a_T - lambda e_dot_i - k1 s_i - k2 sat(s_i / phi)``, with the
  vector boundary layer ``sat(x) = x`` for ``|x| <= 1``, ``x / |x|`` beyond.
  Then ``sigma_dot = -k1 (I + gamma L) sigma - k2 sat(...)``: the surfaces
  reach zero (coupled, so the hunters' errors converge together) and on the
  surface ``e_dot = -lambda e``;
- plus an obstacle term (below) and inter-agent repulsion
  (:func:`gcs.hunt.avoidance.avoidance_accel`, the Olfati-Saber terms,
  scaled by ``agent_gain``).

Target acceleration ``a_T``: finite differences of the reported target
velocity between steps, low-pass filtered (time constant ``accel_tau``) and
limited to ``a_max``; within a step the target is extrapolated at constant
acceleration.

Obstacle term (artificial potential) for every obstacle inflated by
``vehicle_radius + margin`` (:func:`gcs.hunt.obstacles.inflate_all`), with
``d`` the signed distance to the inflated surface
(:func:`gcs.hunt.obstacles.signed_distance`), ``n`` its gradient (central
differences) and ``w = 1 - d / d0`` inside the influence distance ``d0``:

- the part of the sliding-mode control pointing into the obstacle is removed
  in proportion ``w`` and redirected, with the same magnitude, along the
  horizontal tangent (the side that agrees with the control; a head-on
  approach goes counter-clockwise) - a pure potential field stalls in the
  local minimum in front of a cylinder lying on the straight path (Fig. 6);
- a Khatib-style repulsion ``k_obs (1 / d - 1 / d0)`` along ``n``;
- damping of the approach speed ``k_v w max(-v . n, 0)`` along ``n``.

Set-points: as :mod:`gcs.hunt.flocking` - the law drives an internal
double-integrator reference (:class:`gcs.hunt.reference.ReferenceIntegrator`,
``|u| <= a_max``, ``|v| <= v_max``, arena-clamped, leashed to the measured
vehicle) and each step sends ``(p_ref, v_ref, u)``. Yaw points at the target.
Pure and deterministic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gcs.hunt.avoidance import AvoidanceParams, avoidance_accel
from gcs.hunt.obstacles import Obstacle, inflate_all, signed_distance, surface_normals
from gcs.hunt.reference import ReferenceStrategy, clip_norm
from gcs.hunt.strategy import HunterState, Setpoint, TargetState
from protocol.constants import VEHICLE_RADIUS_M


@dataclass(frozen=True)
class SlidingModeParams:
    """Gains of :class:`SlidingModeStrategy` (distances m, accelerations m/s^2, times s).

    Every field may be overridden from ``scenario.strategy.params``
    (``avoidance`` as a table of :class:`gcs.hunt.avoidance.AvoidanceParams` fields).
    """

    lam: float = 1.0  # 1/s: sliding-surface slope (e_dot = -lam e on the surface)
    k1: float = 1.5  # 1/s: linear reaching gain
    k2: float = 1.0  # m/s^2: switching (saturated) reaching gain
    phi: float = 0.5  # m/s: boundary-layer width
    gamma: float = 0.2  # consensus coupling weight
    vehicle_radius: float = VEHICLE_RADIUS_M
    margin: float = 0.25  # obstacle inflation beyond the vehicle radius
    d0: float = 1.0  # influence distance beyond the inflated surface
    k_obs: float = 1.0  # m^2/s^2 ... Khatib repulsion gain
    k_v: float = 2.0  # 1/s: damping of the approach speed near obstacles
    agent_gain: float = 1.0  # scale of the inter-agent repulsion
    avoidance: AvoidanceParams = field(default_factory=AvoidanceParams)
    accel_tau: float = 1.0  # low-pass time constant of the target acceleration estimate
    assignment_cost: str = "distance"  # "distance" or "cosine", used once at the start
    leash: float = 1.5
    max_substep: float = 0.02

    def __post_init__(self) -> None:
        if min(self.lam, self.phi, self.d0, self.accel_tau, self.leash, self.max_substep) <= 0:
            raise ValueError("lam, phi, d0, accel_tau, leash and max_substep must be positive")
        if min(self.k1, self.k2, self.gamma, self.vehicle_radius, self.margin, self.k_obs,
               self.k_v, self.agent_gain) < 0.0:
            raise ValueError("gains, radius and margin must be non-negative")
        if self.assignment_cost not in ("distance", "cosine"):
            raise ValueError(f"assignment_cost must be 'distance' or 'cosine', "
                             f"got {self.assignment_cost!r}")


def sat(x: np.ndarray) -> np.ndarray:
    """Vector boundary layer on rows: ``x`` inside the unit ball, ``x / |x|`` outside."""
    norm = np.linalg.norm(x, axis=1, keepdims=True)
    return x / np.maximum(norm, 1.0)


def obstacle_shaping(u_nom: np.ndarray, p: np.ndarray, v: np.ndarray,
                     inflated: Sequence[Obstacle], params: SlidingModeParams) -> np.ndarray:
    """``u_nom`` (n, 3) with the obstacle terms of the module doc applied (inflated obstacles)."""
    u = u_nom.copy()
    extra = np.zeros_like(u)
    for obstacle in inflated:
        d = signed_distance(obstacle, p)
        near = d < params.d0
        if not np.any(near):
            continue
        n = surface_normals(obstacle, p)
        w = np.clip(1.0 - d / params.d0, 0.0, 1.0)[:, None]
        inward = np.minimum(np.sum(u * n, axis=1, keepdims=True), 0.0)  # <= 0
        removed = -w * inward  # >= 0: magnitude taken out of the inward component
        tangent = np.stack([-n[:, 1], n[:, 0], np.zeros(len(p))], axis=1)  # ccw about z
        tn = np.linalg.norm(tangent, axis=1, keepdims=True)
        tangent = np.where(tn > 1e-6, tangent / np.maximum(tn, 1e-6), 0.0)
        side = np.where(np.sum(u * tangent, axis=1, keepdims=True)
                        >= -0.1 * np.linalg.norm(u, axis=1, keepdims=True), 1.0, -1.0)
        u = u + removed * n + removed * side * tangent
        dd = np.maximum(d, 0.05)[:, None]
        rep = params.k_obs * np.maximum(1.0 / dd - 1.0 / params.d0, 0.0)
        damp = params.k_v * w * np.maximum(-np.sum(v * n, axis=1, keepdims=True), 0.0)
        extra += np.where(near[:, None], (rep + damp) * n, 0.0)
    return u + extra


class SlidingModeStrategy(ReferenceStrategy):
    """Distributed sliding-mode encirclement (reconstruction of ref. [4]); see the module doc."""

    name = "sliding_mode"

    default_params = SlidingModeParams

    def reset(self) -> None:
        super().reset()
        self._target_prev: tuple[float, np.ndarray] | None = None
        self._a_target = np.zeros(3)
        self._obstacles: tuple[Obstacle, ...] | None = None
        self._inflated: tuple[Obstacle, ...] = ()

    def _update_target_accel(self, t: float, target: TargetState) -> np.ndarray:
        prev = self._target_prev
        if prev is not None and t > prev[0]:
            dt = t - prev[0]
            raw = (target.velocity - prev[1]) / dt
            alpha = dt / (self.params.accel_tau + dt)
            self._a_target = clip_norm(
                (self._a_target + alpha * (raw - self._a_target))[None], self.limits.a_max)[0]
        if prev is None or t > prev[0]:
            self._target_prev = (float(t), target.velocity.copy())
        return self._a_target

    def step(self, t: float, hunters: Sequence[HunterState], target: TargetState,
             obstacles: Sequence[Obstacle]) -> list[Setpoint]:
        if not hunters:
            return []
        prm = self.params
        self._assign_once(hunters, target)
        obstacles = tuple(obstacles)
        if obstacles != self._obstacles:
            self._obstacles = obstacles
            self._inflated = inflate_all(obstacles, prm.vehicle_radius, prm.margin)
        a_t = self._update_target_accel(t, target)
        p_t0, v_t0 = target.position, target.velocity
        offsets, inflated = self._offsets, self._inflated
        n = len(hunters)
        coupling = np.eye(n) + prm.gamma * (n * np.eye(n) - np.ones((n, n)))  # I + gamma L

        def law(p: np.ndarray, v: np.ndarray, tau: float) -> np.ndarray:
            p_t = p_t0 + v_t0 * tau + 0.5 * a_t * tau * tau
            v_t = v_t0 + a_t * tau
            e = p - (p_t + offsets)
            e_dot = v - v_t
            s = coupling @ (e_dot + prm.lam * e)
            u = a_t - prm.lam * e_dot - prm.k1 * s - prm.k2 * sat(s / prm.phi)
            if inflated:
                u = obstacle_shaping(u, p, v, inflated, prm)
            if n > 1 and prm.agent_gain > 0.0:
                u = u + prm.agent_gain * avoidance_accel(p, v, prm.avoidance)
            return u

        return self._follow(t, hunters, target, law)
