"""Obstacle geometry: penetration, inflation, signed distance, exact shortest path."""

import numpy as np
import pytest

from gcs.hunt.obstacles import (
    Box,
    Cylinder,
    Sphere,
    inflate_all,
    inflated,
    penetration,
    shortest_path_around_cylinders,
    signed_distance,
    violation,
)

FIG6_CYL = Cylinder(center=(2.5, 2.5), radius=0.5, base=0.0, height=10.0)
FIG5_STARTS = np.array([(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 4)], dtype=float)
FIG5_GOALS = np.array([(1, 1, 9), (1, -1, 7), (-1, 1, 7), (-1, -1, 9)], dtype=float)


def test_cylinder_penetration():
    pts = np.array([[2.5, 2.5, 5.0], [2.75, 2.5, 5.0], [3.0, 2.5, 5.0], [3.5, 2.5, 5.0],
                    [2.5, 2.5, 10.5], [2.5, 2.5, -0.1], [2.5, 2.5, 10.0]])
    np.testing.assert_allclose(penetration(FIG6_CYL, pts), [1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 1.0])


def test_sphere_and_box_penetration():
    s = Sphere(center=(1.0, 2.0, 3.0), radius=2.0)
    np.testing.assert_allclose(penetration(s, np.array([[1, 2, 3], [2, 2, 3], [1, 2, 6.0]])),
                               [1.0, 0.5, 0.0])
    b = Box(center=(0.0, 0.0, 1.0), half_sizes=(1.0, 2.0, 4.0))
    np.testing.assert_allclose(
        penetration(b, np.array([[0, 0, 1], [0.5, 0, 1], [0, 1.5, 1], [0, 0, 4], [1.2, 0, 1.0]])),
        [1.0, 0.5, 0.25, 0.25, 0.0])


def test_inflation_grows_every_direction():
    c = inflated(FIG6_CYL, 0.35)
    assert c == Cylinder(center=(2.5, 2.5), radius=0.85, base=-0.35, height=10.7)
    assert inflated(Sphere((0, 0, 0), 1.0), 0.5) == Sphere((0, 0, 0), 1.5)
    assert inflated(Box((0, 0, 0), (1, 2, 3)), 0.5) == Box((0, 0, 0), (1.5, 2.5, 3.5))
    assert inflate_all([FIG6_CYL]) == (inflated(FIG6_CYL, 0.5),)  # 0.25 m vehicle + 0.25 m
    with pytest.raises(ValueError, match="non-negative"):
        inflated(FIG6_CYL, -0.1)


def test_invalid_obstacles_raise():
    with pytest.raises(ValueError, match="radius"):
        Cylinder((0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match="sphere radius"):
        Sphere((0.0, 0.0, 0.0), -1.0)
    with pytest.raises(ValueError, match="half sizes"):
        Box((0.0, 0.0, 0.0), (1.0, 0.0, 1.0))


def test_signed_distance():
    pts = np.array([[2.5, 2.5, 5.0], [4.0, 2.5, 5.0], [2.5, 2.5, 12.0], [3.5, 2.5, 11.0]])
    np.testing.assert_allclose(signed_distance(FIG6_CYL, pts),
                               [-0.5, 1.0, 2.0, np.hypot(0.5, 1.0)])
    b = Box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    np.testing.assert_allclose(signed_distance(b, np.array([[0, 0, 0.5], [3, 0, 0], [2, 2, 0]])),
                               [-0.5, 2.0, np.sqrt(2.0)])
    s = Sphere((0.0, 0.0, 0.0), 1.0)
    np.testing.assert_allclose(signed_distance(s, np.array([[0, 0, 3.0]])), [2.0])


def test_violation_is_sum_of_means():
    pts = np.array([[[2.5, 2.5, 5.0], [2.75, 2.5, 5.0], [9.0, 9.0, 5.0], [9.0, 9.0, 5.0]]])
    sphere = Sphere((9.0, 9.0, 5.0), 1.0)
    np.testing.assert_allclose(violation([FIG6_CYL, sphere], pts), [1.5 / 4 + 2.0 / 4])
    np.testing.assert_allclose(violation([], pts), [0.0])


def test_shortest_path_textbook_case():
    # unit circle, start/goal 2 m either side: tangents sqrt(3), arc pi/3
    cyl = Cylinder((0.0, 0.0), 1.0)
    length = shortest_path_around_cylinders(np.array([-2.0, 0, 0]), np.array([2.0, 0, 0]), [cyl])
    assert length == pytest.approx(2 * np.sqrt(3.0) + np.pi / 3, rel=1e-12)
    # with a climb, z is linear in horizontal arc length
    length = shortest_path_around_cylinders(np.array([-2.0, 0, 0]), np.array([2.0, 0, 3]), [cyl])
    assert length == pytest.approx(np.hypot(2 * np.sqrt(3.0) + np.pi / 3, 3.0), rel=1e-12)


def test_shortest_path_unblocked_is_straight():
    s, g = np.array([-2.0, 1.5, 0.0]), np.array([2.0, 1.5, 1.0])
    assert shortest_path_around_cylinders(s, g, [Cylinder((0.0, 0.0), 1.0)]) == np.hypot(4, 1)


def test_fig6_exact_bound_is_24_14():
    lengths = [shortest_path_around_cylinders(s, g, [FIG6_CYL])
               for s, g in zip(FIG5_STARTS, FIG5_GOALS, strict=True)]
    assert sum(lengths) == pytest.approx(24.137, abs=5e-4)
    np.testing.assert_allclose(lengths[1:], np.linalg.norm(FIG5_GOALS - FIG5_STARTS, axis=1)[1:])
    # grown by the vehicle radius (the report's bound: no collision on the way): 24.248 m
    touching = sum(shortest_path_around_cylinders(s, g, [inflated(FIG6_CYL, 0.25)])
                   for s, g in zip(FIG5_STARTS, FIG5_GOALS, strict=True))
    assert touching == pytest.approx(24.2481, abs=5e-4)
    # the planner's cylinder (vehicle radius + 0.25 m margin, 1.0 m): 24.409 m
    inflated_total = sum(shortest_path_around_cylinders(s, g, inflate_all([FIG6_CYL]))
                         for s, g in zip(FIG5_STARTS, FIG5_GOALS, strict=True))
    assert inflated_total == pytest.approx(24.4089, abs=5e-4)


def test_shortest_path_rejects_unhandled_cases():
    with pytest.raises(ValueError, match="inside cylinder"):
        shortest_path_around_cylinders(np.array([2.5, 2.6, 5]), np.zeros(3) + 9, [FIG6_CYL])
    with pytest.raises(ValueError, match="z range"):
        shortest_path_around_cylinders(np.array([4.0, 4, 5]), np.array([1.0, 1, 12]),
                                       [FIG6_CYL])
    with pytest.raises(ValueError, match="2 cylinders block"):
        shortest_path_around_cylinders(np.array([-3.0, 0, 0]), np.array([3.0, 0, 0]),
                                       [Cylinder((-1.0, 0.0), 0.5), Cylinder((1.0, 0.0), 0.5)])
