"""Olfati-Saber avoidance: building blocks, antisymmetry, exact cut-offs, downwash."""

import numpy as np
import pytest

from gcs.hunt.avoidance import (
    AvoidanceParams,
    avoidance_accel,
    bump,
    phi_beta,
    sigma_1,
    sigma_grad,
    sigma_norm,
    sigma_norm_of_distance,
)

P = AvoidanceParams()
NO_WASH = AvoidanceParams(c1_wash=0.0)


def _pair(q0, q1, v0=(0, 0, 0), v1=(0, 0, 0), params=P):
    return avoidance_accel(np.array([q0, q1], float), np.array([v0, v1], float), params)


def test_sigma_norm_gradient_and_sigma_1():
    assert sigma_norm(np.array([3.0, 4.0, 0.0])) == pytest.approx((np.sqrt(3.5) - 1) / 0.1)
    assert sigma_norm_of_distance(5.0) == pytest.approx((np.sqrt(3.5) - 1) / 0.1)
    np.testing.assert_allclose(sigma_grad(np.array([3.0, 4.0, 0.0])),
                               np.array([3.0, 4.0, 0.0]) / np.sqrt(3.5))
    # the gradient is the derivative of the sigma-norm
    z, h = np.array([0.3, -1.2, 2.0]), 1e-6
    num = [(sigma_norm(z + h * e) - sigma_norm(z - h * e)) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(num, sigma_grad(z), rtol=1e-7)
    np.testing.assert_allclose(sigma_1(np.array([0.0, 1.0, -3.0])),
                               [0.0, 1 / np.sqrt(2), -3 / np.sqrt(10)])


def test_bump_function():
    z = np.array([0.0, 0.29, 0.3, 0.65, 1.0, 1.2, -0.0])
    np.testing.assert_allclose(bump(z, 0.3), [1.0, 1.0, 1.0, 0.5, 0.0, 0.0, 1.0], atol=1e-15)
    assert bump(np.array(1.0), 0.3) == 0.0  # exactly


def test_phi_beta_repels_and_vanishes_at_d_b():
    d_b = float(sigma_norm_of_distance(1.5))
    z = np.linspace(0.0, 2 * d_b, 50)
    phi = phi_beta(z, d_b, 0.3)
    assert np.all(phi <= 0.0)
    assert np.all(phi[z < d_b] < 0.0)
    np.testing.assert_array_equal(phi[z >= d_b], 0.0)
    assert phi_beta(np.array(0.0), d_b, 0.3) == pytest.approx(sigma_1(-d_b) - 1.0)


def test_horizontal_pair_repels_horizontally_and_antisymmetric():
    u = _pair((0, 0, 5), (1.0, 0, 5))
    assert u[0, 0] < -1.0  # pushed away from the neighbour, ~1.3 c1 at 1 m
    np.testing.assert_array_equal(u[:, 1:], 0.0)
    np.testing.assert_array_equal(u[0], -u[1])
    # exact value of eq. 7 for this pair
    d_b = float(sigma_norm_of_distance(1.5))
    z = float(sigma_norm_of_distance(1.0))
    expected = P.c1_xy * phi_beta(np.array(z), d_b, P.r_bet) / np.sqrt(1.1)
    assert u[0, 0] == pytest.approx(float(expected), rel=1e-12)


def test_vertical_pair_repels_vertically():
    u = _pair((0, 0, 5), (0.8, 0.0, 5.5), params=NO_WASH)
    assert u[0, 2] < 0.0 < u[1, 2]
    assert u[0, 0] < 0.0 < u[1, 0]
    np.testing.assert_array_equal(u[0], -u[1])


def test_many_agents_forces_are_pairwise_antisymmetric():
    rng = np.random.default_rng(4)
    q = rng.uniform([-1.5, -1.5, 4.0], [1.5, 1.5, 6.0], size=(7, 3))
    v = rng.normal(size=(7, 3))
    u = avoidance_accel(q, v, P)
    assert np.abs(u).max() > 0.1
    np.testing.assert_allclose(u.sum(axis=0), 0.0, atol=1e-12)
    for i, j in [(0, 1), (2, 5), (3, 6)]:
        uij = avoidance_accel(q[[i, j]], v[[i, j]], P)
        np.testing.assert_allclose(uij[0], -uij[1], atol=1e-15)
        assert np.linalg.norm(uij[0]) == pytest.approx(np.linalg.norm(uij[1]))


@pytest.mark.parametrize("q1", [(1.5, 0, 5), (1.6, 0, 5), (0, 3.0, 5), (1.2, 0.9, 5.0),
                                (1.0, 0, 6.0), (1.0, 0, 3.5), (0.6, 0, 7.0), (0, 0, 8.0),
                                (0, 0, 2.0), (0.2, 0.1, 9.0)])
def test_exactly_zero_past_cut_off(q1):
    u = _pair((0, 0, 5), q1, v0=(1, 2, 3), v1=(-1, 0, 2))
    np.testing.assert_array_equal(u, 0.0)


def test_just_inside_cut_off_is_not_zero():
    assert np.abs(_pair((0, 0, 5), (1.49, 0, 5))).max() > 0.0
    assert np.abs(_pair((0, 0, 5), (0.0, 0, 7.9))).max() > 0.0


def test_downwash_neighbour_far_above_separates_vertically():
    gap = 2.5  # far beyond h_sens = 1 m, inside the 3 m wash column
    u = _pair((0, 0, 4.0), (0.0, 0.0, 4.0 + gap))
    assert u[0, 2] < -0.01  # lower one pushed down
    assert u[1, 2] > 0.01  # upper one pushed up
    np.testing.assert_array_equal(u[:, :2], 0.0)
    np.testing.assert_array_equal(u[0], -u[1])
    # the same geometry without the downwash term: no interaction at all
    np.testing.assert_array_equal(_pair((0, 0, 4.0), (0, 0, 4.0 + gap), params=NO_WASH), 0.0)


def test_downwash_pushes_aside_when_offset():
    u = _pair((0, 0, 4.0), (0.3, 0.0, 6.0))
    assert u[0, 0] < 0.0 < u[1, 0]  # lower one moves out of the wash column
    assert u[0, 2] < 0.0 < u[1, 2]
    np.testing.assert_array_equal(_pair((0, 0, 4.0), (0.3, 0.0, 6.0), params=NO_WASH), 0.0)


def test_velocity_consensus_damps_relative_velocity():
    u = _pair((0, 0, 5), (0, 1.0, 5.0), v0=(1.0, 0, 0), v1=(-1.0, 0, 0))
    assert u[0, 0] == pytest.approx(-P.c2 * 2.0 * float(bump(
        sigma_norm_of_distance(1.0) / sigma_norm_of_distance(1.5), P.r_bet)))
    assert u[1, 0] == pytest.approx(-u[0, 0])


def test_inactive_agents_neither_push_nor_are_pushed():
    q = np.array([[0, 0, 5], [1.0, 0, 5], [0, 1.0, 5]], float)
    u = avoidance_accel(q, np.zeros((3, 3)), P, active=np.array([True, True, False]))
    np.testing.assert_array_equal(u[2], 0.0)
    np.testing.assert_array_equal(u, np.vstack([_pair(q[0], q[1]), [0, 0, 0]]))


def test_coincident_and_single_agents_give_finite_zero():
    np.testing.assert_array_equal(_pair((1, 1, 1), (1, 1, 1)), 0.0)
    np.testing.assert_array_equal(avoidance_accel(np.zeros((1, 3)), np.zeros((1, 3))), 0.0)


def test_invalid_params_raise():
    with pytest.raises(ValueError):
        AvoidanceParams(r_bet=1.0)
    with pytest.raises(ValueError):
        AvoidanceParams(r_sens=0.0)
