"""Downwash model: the documented shape, the scale for this vehicle, and no NaN anywhere."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.constants import STANDARD_GRAVITY
from vehicle_emulator.downwash import (
    DEFAULT_PARAMS,
    DownwashParams,
    accumulate_exposure,
    downwash_force,
    downwash_magnitudes,
)

WEIGHT = 1.0 * STANDARD_GRAVITY
HOVER = WEIGHT


def below(dz: float, dxy: float = 0.0) -> float:
    return float(downwash_magnitudes([0, 0, 0], [[dxy, 0, dz]], [HOVER])[0])


def test_one_metre_below_is_clearly_measurable():
    assert 0.1 * WEIGHT <= below(1.0) <= 0.3 * WEIGHT
    assert below(1.0) == pytest.approx(0.2 * WEIGHT, rel=1e-3)


def test_follows_the_formula_in_its_range():
    p = DEFAULT_PARAMS
    for dz, dxy in [(1.0, 0.0), (1.5, 0.3), (2.0, 0.5), (4.0, 1.0)]:
        alpha = p.gain_n * (p.rotor_radius_m / (4 * dz)) ** 2
        beta = p.width_at_zero_m + p.width_growth * dz
        assert below(dz, dxy) == pytest.approx(alpha * math.exp(-((dxy / beta) ** 2) / 2))


def test_decays_with_gap_and_with_offset():
    gaps = [below(dz) for dz in (1.0, 1.5, 2.0, 3.0, 4.0)]
    assert all(a > b for a, b in zip(gaps, gaps[1:], strict=False))
    offsets = [below(1.0, dxy) for dxy in (0.0, 0.2, 0.4, 0.8)]
    assert all(a > b for a, b in zip(offsets, offsets[1:], strict=False))


def test_three_metres_aside_is_nothing():
    for dz in (0.5, 1.0, 2.0):
        assert below(dz, 3.0) < 1e-3
        assert below(dz, 3.0) < 1e-3 * below(dz)


def test_no_upward_wash_and_nothing_beyond_range():
    assert below(0.0) == 0.0
    assert below(-1.0) == 0.0
    assert below(-0.01, 0.0) == 0.0
    assert below(DEFAULT_PARAMS.max_range_m + 0.01) == 0.0
    assert below(DEFAULT_PARAMS.max_range_m) > 0.0


def test_small_gaps_are_capped_not_infinite():
    for dz in (1e-12, 1e-6, 0.01, 0.1, 0.3):
        f = below(dz)
        assert math.isfinite(f) and 0 < f <= DEFAULT_PARAMS.max_force_n
    assert below(1e-12) == DEFAULT_PARAMS.max_force_n


def test_scales_with_the_upper_vehicles_thrust():
    at = lambda thrust: float(downwash_magnitudes([0, 0, 0], [[0, 0, 1]], [thrust])[0])  # noqa: E731
    assert at(0.0) == 0.0
    assert at(2 * HOVER) == pytest.approx(2 * at(HOVER))
    assert at(-5.0) == 0.0  # nonsense thrust: no wash
    assert at(math.nan) == pytest.approx(at(HOVER))  # unknown: assume hover
    assert at(1e9) == pytest.approx(DEFAULT_PARAMS.max_thrust_ratio * at(HOVER))


def test_vectorised_sum_points_down():
    others = np.array([[0, 0, 1.0], [0.2, 0, 2.0], [0, 0, -1.0], [3, 3, 1.0]])
    magnitudes = downwash_magnitudes([0, 0, 0], others)
    assert magnitudes.shape == (4,)
    assert magnitudes[2] == 0.0 and magnitudes[3] < 1e-6
    force = downwash_force([0, 0, 0], others)
    assert force.shape == (3,)
    assert force[0] == 0.0 and force[1] == 0.0
    assert force[2] == pytest.approx(-magnitudes.sum())
    assert force[2] < 0


def test_no_nan_anywhere():
    weird = np.array(
        [
            [0, 0, 0],  # coincident
            [np.nan, 0, 1],
            [0, np.inf, 1],
            [0, 0, -np.inf],
            [1e300, 1e300, 1e300],
            [0, 0, 1e-300],
        ]
    )
    thrust = np.array([HOVER, np.nan, np.inf, -np.inf, HOVER, HOVER])
    for own in ([0, 0, 0], [np.nan, 0, 0]):
        m = downwash_magnitudes(own, weird, thrust)
        assert np.all(np.isfinite(m)) and np.all(m >= 0)
        assert np.all(np.isfinite(downwash_force(own, weird, thrust)))
    assert downwash_magnitudes([0, 0, 0], np.zeros((0, 3))).shape == (0,)
    assert np.array_equal(downwash_force([0, 0, 0], []), [0.0, 0.0, 0.0])


def test_params_are_validated():
    with pytest.raises(ValueError):
        DownwashParams(width_at_zero_m=0.0)
    with pytest.raises(ValueError):
        DownwashParams(min_gap_m=-1.0)
    with pytest.raises(ValueError):
        DownwashParams(gain_n=math.nan)
    # a zero-growth width is fine: beta stays positive
    p = DownwashParams(width_growth=0.0)
    assert float(p.beta(100.0)) == p.width_at_zero_m


def test_exposure_accumulates_only_above_threshold():
    threshold = DEFAULT_PARAMS.exposure_threshold_n
    e = 0.0
    dt = 0.02
    for dz in (1.0, 1.0, 3.0, 1.0):  # 1 m below is above threshold, 3 m below is not
        e = accumulate_exposure(e, below(dz), dt, threshold)
    assert e == pytest.approx(3 * dt)
    assert below(3.0) < threshold < below(1.0)
    assert accumulate_exposure(1.0, math.nan, dt) == 1.0
    assert accumulate_exposure(1.0, 10.0, -dt) == 1.0
    assert accumulate_exposure(1.0, 10.0, math.nan) == 1.0
