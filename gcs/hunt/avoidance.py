"""Inter-agent collision avoidance (paper section 2.3, eq. 7-13): Olfati-Saber terms.

Building blocks (``eps`` = 0.1):

- sigma-norm ``||z||_s = (sqrt(1 + eps ||z||^2) - 1) / eps`` and its gradient
  ``n_ij = (q_j - q_i) / sqrt(1 + eps ||q_j - q_i||^2)``;
- ``sigma_1(z) = z / sqrt(1 + z^2)``;
- bump ``rho_h(z)``: 1 on [0, h), ``(1 + cos(pi (z - h) / (1 - h))) / 2`` on
  [h, 1], 0 beyond (exactly);
- repulsive action ``phi_beta(z) = rho_h(z / d_b) (sigma_1(z - d_b) - 1) <= 0``.

The control is ``u_i = c1 sum_j phi(||q_j - q_i||_s) n_ij + c2 sum_j b_ij (p_j - p_i)``
split into the paper's two conflicts, each inside a cylinder around agent i:

- xy conflict: neighbours within ``r_sens`` horizontally (and ``h_sens``
  vertically). Horizontal components only, ``d_b = ||r_sens||_s`` and bump
  ``h = r_bet``, so the push is horizontal and vanishes at ``r_sens``.
- z conflict: neighbours within ``h_sens`` vertically (and ``r_sens``
  horizontally). Vertical components only, ``d_b = ||h_sens||_s``, bump
  ``h = h_bet``.
- downwash: a neighbour above (or below) within ``wash_radius`` horizontally
  and ``wash_height`` vertically is a z conflict even at a gap larger than
  ``h_sens``: the pair is pushed apart vertically and aside horizontally
  (until it leaves the wash column), with ``d_b`` of ``wash_height`` and
  ``wash_radius``. Where both regions apply, the stronger push is used.

Each conflict term is multiplied by the bump of the *other* coordinate, so a
pair interacts only inside the cylinder and every term is exactly zero past
the cut-offs. All weights depend only on ``|dxy|`` and ``|dz|`` and the
directions are odd in ``q_j - q_i``: forces are antisymmetric, ``u_ij = -u_ji``.
Velocity consensus ``b_ij = rho(xy) rho(z)`` over the sensing cylinder.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AvoidanceParams:
    """Avoidance settings; distances in m, gains give accelerations in m/s^2.

    The peak push of one neighbour is about ``1.3 * c1`` (near 2/3 of the
    cut-off); it is zero at zero distance (the sigma-norm gradient vanishes)
    and exactly zero at and beyond the cut-off.
    """

    eps: float = 0.1  # sigma-norm parameter
    r_sens: float = 1.5  # horizontal cut-off of the sensing cylinder
    h_sens: float = 1.0  # vertical cut-off of the sensing cylinder
    r_bet: float = 0.3  # bump plateau (fraction) for horizontal terms
    h_bet: float = 0.3  # bump plateau (fraction) for vertical terms
    c1_xy: float = 2.0  # horizontal repulsion gain
    c1_z: float = 2.0  # vertical repulsion gain
    c2: float = 0.5  # velocity consensus (damping) gain, 1/s
    wash_radius: float = 0.6  # rotor-wash column radius below a vehicle
    wash_height: float = 3.0  # rotor-wash column depth below a vehicle
    c1_wash: float = 1.5  # downwash separation gain

    def __post_init__(self) -> None:
        if not (0.0 < self.r_bet < 1.0 and 0.0 < self.h_bet < 1.0):
            raise ValueError("r_bet and h_bet must lie in (0, 1)")
        if min(self.eps, self.r_sens, self.h_sens) <= 0.0:
            raise ValueError("eps, r_sens and h_sens must be positive")
        if self.wash_radius < 0.0 or self.wash_height < 0.0:
            raise ValueError("wash_radius and wash_height must be non-negative")


DEFAULT_AVOIDANCE = AvoidanceParams()


def sigma_norm(z: np.ndarray, eps: float = 0.1, axis: int = -1) -> np.ndarray:
    """``(sqrt(1 + eps ||z||^2) - 1) / eps`` along ``axis``."""
    z = np.asarray(z, dtype=float)
    return (np.sqrt(1.0 + eps * np.sum(z * z, axis=axis)) - 1.0) / eps


def sigma_norm_of_distance(d: np.ndarray | float, eps: float = 0.1) -> np.ndarray:
    """The sigma-norm of a vector of Euclidean length ``d``."""
    d = np.asarray(d, dtype=float)
    return (np.sqrt(1.0 + eps * d * d) - 1.0) / eps


def sigma_grad(z: np.ndarray, eps: float = 0.1) -> np.ndarray:
    """Gradient ``z / sqrt(1 + eps ||z||^2)`` of the sigma-norm (..., k) -> (..., k)."""
    z = np.asarray(z, dtype=float)
    return z / np.sqrt(1.0 + eps * np.sum(z * z, axis=-1, keepdims=True))


def sigma_1(z: np.ndarray) -> np.ndarray:
    """``z / sqrt(1 + z^2)``."""
    z = np.asarray(z, dtype=float)
    return z / np.sqrt(1.0 + z * z)


def bump(z: np.ndarray, h: float) -> np.ndarray:
    """Bump ``rho_h``: 1 on [0, h), cosine fall on [h, 1], exactly 0 beyond 1."""
    z = np.asarray(z, dtype=float)
    fall = 0.5 * (1.0 + np.cos(np.pi * (z - h) / (1.0 - h)))
    return np.where(z < h, 1.0, np.where(z < 1.0, fall, 0.0))


def phi_beta(z: np.ndarray, d_b: float, h: float) -> np.ndarray:
    """Repulsive action ``rho_h(z / d_b) (sigma_1(z - d_b) - 1)``: <= 0, zero for z >= d_b."""
    z = np.asarray(z, dtype=float)
    return bump(z / d_b, h) * (sigma_1(z - d_b) - 1.0)


def avoidance_accel(
    positions: np.ndarray,
    velocities: np.ndarray,
    params: AvoidanceParams = DEFAULT_AVOIDANCE,
    active: np.ndarray | None = None,
) -> np.ndarray:
    """Avoidance acceleration (N, 3) for all agents at once (ENU).

    ``positions``, ``velocities`` (N, 3). ``active`` (N,) bool optionally
    removes agents (e.g. on the ground) from the interaction both ways.
    """
    q = np.asarray(positions, dtype=float).reshape(-1, 3)
    p = np.asarray(velocities, dtype=float).reshape(-1, 3)
    n = q.shape[0]
    if n < 2:
        return np.zeros((n, 3))
    eps = params.eps
    dq = q[None, :, :] - q[:, None, :]  # [i, j] = q_j - q_i
    dp = p[None, :, :] - p[:, None, :]
    dxy = dq[..., :2]
    dz = dq[..., 2]
    dist_xy = np.sqrt(np.sum(dxy * dxy, axis=-1))
    dist_z = np.abs(dz)
    s_xy = sigma_norm_of_distance(dist_xy, eps)
    s_z = sigma_norm_of_distance(dist_z, eps)
    n_xy = dxy / np.sqrt(1.0 + eps * dist_xy * dist_xy)[..., None]
    n_z = dz / np.sqrt(1.0 + eps * dz * dz)

    db_xy = float(sigma_norm_of_distance(params.r_sens, eps))
    db_z = float(sigma_norm_of_distance(params.h_sens, eps))
    g_xy = bump(s_xy / db_xy, params.r_bet)
    g_z = bump(s_z / db_z, params.h_bet)
    w_xy = params.c1_xy * phi_beta(s_xy, db_xy, params.r_bet) * g_z
    w_z = params.c1_z * phi_beta(s_z, db_z, params.h_bet) * g_xy

    if params.wash_radius > 0.0 and params.wash_height > 0.0 and params.c1_wash > 0.0:
        dbw_xy = float(sigma_norm_of_distance(params.wash_radius, eps))
        dbw_z = float(sigma_norm_of_distance(params.wash_height, eps))
        gw_xy = bump(s_xy / dbw_xy, params.r_bet)
        gw_z = bump(s_z / dbw_z, params.h_bet)
        ww_xy = params.c1_wash * phi_beta(s_xy, dbw_xy, params.r_bet) * gw_z
        ww_z = params.c1_wash * phi_beta(s_z, dbw_z, params.h_bet) * gw_xy
        w_xy = np.minimum(w_xy, ww_xy)
        w_z = np.minimum(w_z, ww_z)

    b = params.c2 * g_xy * g_z
    mask = ~np.eye(n, dtype=bool)
    if active is not None:
        act = np.asarray(active, dtype=bool).reshape(n)
        mask &= act[:, None] & act[None, :]
    w_xy = np.where(mask, w_xy, 0.0)
    w_z = np.where(mask, w_z, 0.0)
    b = np.where(mask, b, 0.0)

    u = np.zeros((n, 3))
    u[:, :2] = np.einsum("ij,ijk->ik", w_xy, n_xy)
    u[:, 2] = np.sum(w_z * n_z, axis=1)
    u += np.einsum("ij,ijk->ik", b, dp)
    return u
