"""Downwash: the force an upper vehicle's rotor wash exerts on a vehicle below it.

The model published multi-drone simulators use, scaled to this vehicle (1 kg, 0.2 m arms,
rotor radius about 0.1 m). For a neighbour at a height ``dz > 0`` above this vehicle and a
horizontal offset ``dxy``, the force is straight down (-z, ENU) with magnitude::

    F = alpha(dz) * exp(-(dxy / beta(dz))**2 / 2)
    alpha(dz) = min(gain_n * (rotor_radius_m / (4 * max(dz, min_gap_m)))**2, max_force_n)
                * thrust_ratio
    beta(dz)  = width_at_zero_m + width_growth * dz        (the wash cone widens with the gap)
    thrust_ratio = neighbour thrust / reference_thrust_n  (a neighbour at hover: 1; idle: 0)

and zero for ``dz <= 0`` (no upward wash) and beyond ``max_range_m``. With the defaults,
1 m straight below a hovering neighbour feels 1.96 N (20 % of this vehicle's weight), 2 m
below 0.49 N, 3 m aside nothing measurable (about 1e-12 N). Contributions of several
neighbours add up. Nothing here can produce NaN: gaps and widths are floored, non-finite
inputs contribute nothing, unknown (non-finite) thrust counts as hover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from protocol.constants import STANDARD_GRAVITY

_MIN_WIDTH_M = 1e-6


@dataclass(frozen=True)
class DownwashParams:
    """The downwash model's parameters (SI units), defaults scaled to the 1 kg quadrotor.

    rotor_radius_m: rotor radius of the upper vehicle (r_prop in alpha).
    gain_n: alpha's scale k (N); chosen so that 1 m below a hovering vehicle feels 20 % of
        the reference weight: 0.2 * 9.81 / (0.1 / 4)**2 = 3138 N.
    max_force_n: cap on alpha at the reference thrust (the wash cannot push harder than a
        fraction of the upper vehicle's thrust; the r/dz law diverges at small gaps).
    min_gap_m: gap floor in alpha's formula (guards the division).
    width_at_zero_m, width_growth: beta(dz) = width_at_zero_m + width_growth * dz (m).
    max_range_m: no downwash beyond this vertical gap.
    reference_thrust_n: thrust at which alpha holds as written (hover of 1 kg).
    max_thrust_ratio: cap on neighbour thrust / reference thrust.
    exposure_threshold_n: a downwash force above this counts as exposure (about 10 % of the
        reference weight).
    """

    rotor_radius_m: float = 0.1
    gain_n: float = 3138.0
    max_force_n: float = 5.0
    min_gap_m: float = 0.05
    width_at_zero_m: float = 0.25
    width_growth: float = 0.15
    max_range_m: float = 5.0
    reference_thrust_n: float = 1.0 * STANDARD_GRAVITY
    max_thrust_ratio: float = 3.0
    exposure_threshold_n: float = 1.0

    def __post_init__(self) -> None:
        positive = (
            "rotor_radius_m",
            "max_force_n",
            "min_gap_m",
            "width_at_zero_m",
            "max_range_m",
            "reference_thrust_n",
            "max_thrust_ratio",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"DownwashParams.{name} must be a finite number > 0, got {value}")
        for name in ("gain_n", "width_growth", "exposure_threshold_n"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"DownwashParams.{name} must be a finite number >= 0, got {value}")

    def alpha(self, dz: ArrayLike, thrust_ratio: ArrayLike = 1.0) -> np.ndarray:
        """Peak force (N) at vertical gap dz (m) for a neighbour at the given thrust ratio."""
        gap = np.maximum(np.asarray(dz, dtype=float), self.min_gap_m)
        peak = np.minimum(self.gain_n * (self.rotor_radius_m / (4.0 * gap)) ** 2, self.max_force_n)
        return peak * np.asarray(thrust_ratio, dtype=float)

    def beta(self, dz: ArrayLike) -> np.ndarray:
        """Gaussian width (m) of the wash at vertical gap dz (m); always > 0."""
        width = self.width_at_zero_m + self.width_growth * np.asarray(dz, dtype=float)
        return np.maximum(width, _MIN_WIDTH_M)


DEFAULT_PARAMS = DownwashParams()


def downwash_magnitudes(
    own_position: ArrayLike,
    neighbour_positions: ArrayLike,
    neighbour_thrust_n: ArrayLike | None = None,
    params: DownwashParams = DEFAULT_PARAMS,
) -> np.ndarray:
    """Downwash force magnitude (N, >= 0, finite) from each neighbour: shape (N,).

    own_position (3,) and neighbour_positions (N, 3) in ENU; neighbour_thrust_n (N,) or None
    (every neighbour at the reference thrust).
    """
    own = np.asarray(own_position, dtype=float).reshape(3)
    others = np.asarray(neighbour_positions, dtype=float).reshape(-1, 3)
    n = others.shape[0]
    if n == 0 or not np.all(np.isfinite(own)):
        return np.zeros(n)
    if neighbour_thrust_n is None:
        ratio = np.ones(n)
    else:
        thrust = np.broadcast_to(np.asarray(neighbour_thrust_n, dtype=float), (n,))
        ratio = np.where(np.isfinite(thrust), thrust / params.reference_thrust_n, 1.0)
        ratio = np.clip(ratio, 0.0, params.max_thrust_ratio)
    finite = np.all(np.isfinite(others), axis=1)
    others = np.where(finite[:, None], others, own)
    dz = others[:, 2] - own[2]
    dxy = np.hypot(others[:, 0] - own[0], others[:, 1] - own[1])
    active = finite & (dz > 0.0) & (dz <= params.max_range_m)
    force = params.alpha(dz, ratio) * np.exp(-0.5 * (dxy / params.beta(dz)) ** 2)
    return np.where(active, force, 0.0)


def downwash_force(
    own_position: ArrayLike,
    neighbour_positions: ArrayLike,
    neighbour_thrust_n: ArrayLike | None = None,
    params: DownwashParams = DEFAULT_PARAMS,
) -> np.ndarray:
    """Total downwash force vector (N, ENU) on this vehicle: (0, 0, -sum of magnitudes)."""
    total = float(
        np.sum(downwash_magnitudes(own_position, neighbour_positions, neighbour_thrust_n, params))
    )
    return np.array([0.0, 0.0, -total])


def accumulate_exposure(
    exposure_s: float,
    force_n: float,
    dt: float,
    threshold_n: float = DEFAULT_PARAMS.exposure_threshold_n,
) -> float:
    """Exposure after a step of dt seconds: + dt when the force magnitude exceeds the threshold."""
    if not math.isfinite(dt) or dt <= 0.0:
        return exposure_s
    if math.isfinite(force_n) and abs(force_n) > threshold_n:
        return exposure_s + dt
    return exposure_s
