"""PSO path planner: spline basis, straight-line bounds, the Fig. 6 cylinder, determinism."""

import numpy as np
import pytest

from gcs.hunt.formation import formation_offsets, formation_vertices
from gcs.hunt.obstacles import (
    Box,
    Cylinder,
    Sphere,
    inflate_all,
    shortest_path_around_cylinders,
)
from gcs.hunt.pso import PSOParams, plan_path, plan_paths, spline_basis

FIG4_STARTS = np.array([(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 5)], dtype=float)
FIG5_STARTS = np.array([(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 4)], dtype=float)
FIG4_GOALS = formation_vertices(np.array([0.0, 0.0, 3.0]), formation_offsets("tetrahedron", 4))
FIG5_GOALS = formation_vertices(np.array([0.0, 0.0, 8.0]), formation_offsets("tetrahedron", 4))
FIG6_CYL = Cylinder(center=(2.5, 2.5), radius=0.5, base=0.0, height=10.0)
# the optimiser itself: no straight-line seed, no feasible-straight shortcut
RAW = PSOParams(seed_straight=False, skip_feasible_straight=False)


def test_spline_basis_properties():
    b = spline_basis(3, 100)
    assert b.shape == (100, 5)
    assert not b.flags.writeable
    assert spline_basis(3, 100) is b  # cached
    np.testing.assert_allclose(b.sum(axis=1), 1.0, atol=1e-12)  # partition of unity
    np.testing.assert_allclose(b[0], [1, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(b[-1], [0, 0, 0, 0, 1], atol=1e-15)
    # not-a-knot reproduces any cubic exactly
    t_k, t_s = np.linspace(0, 1, 5), np.linspace(0, 1, 100)

    def cubic(t):
        return 2.0 - 3.0 * t + 5.0 * t**2 - 7.0 * t**3

    np.testing.assert_allclose(b @ cubic(t_k), cubic(t_s), atol=1e-12)
    with pytest.raises(ValueError):
        spline_basis(0, 100)


@pytest.mark.parametrize("starts,goals,bound", [(FIG4_STARTS, FIG4_GOALS, 17.44),
                                                (FIG5_STARTS, FIG5_GOALS, 24.05)])
def test_obstacle_free_reaches_straight_line_bound(starts, goals, bound):
    exact = float(np.linalg.norm(goals - starts, axis=1).sum())
    assert exact == pytest.approx(bound, abs=0.005)
    result = plan_paths(starts, goals, [], np.random.default_rng(0))
    assert result.total_length <= 1.01 * exact
    assert result.iterations == 0  # the straight line is provably optimal
    for seed in range(3):  # the swarm alone, from random particles, gets there too
        raw = plan_paths(starts, goals, [], np.random.default_rng(seed), RAW)
        assert raw.total_length <= 1.01 * exact
        assert raw.iterations < RAW.max_iter  # early stop fired
        for path, s, g in zip(raw.paths, starts, goals, strict=True):
            np.testing.assert_allclose(path.points[0], s, atol=1e-12)
            np.testing.assert_allclose(path.points[-1], g, atol=1e-12)


def test_fig6_cylinder_feasible_and_near_exact_bound_every_seed():
    exact = sum(shortest_path_around_cylinders(s, g, [FIG6_CYL])
                for s, g in zip(FIG5_STARTS, FIG5_GOALS, strict=True))
    assert exact == pytest.approx(24.14, abs=0.005)
    dense = spline_basis(3, 2000)
    for seed in range(10):
        result = plan_paths(FIG5_STARTS, FIG5_GOALS, [FIG6_CYL], np.random.default_rng(seed))
        assert all(p.violation == 0.0 for p in result.paths), seed
        assert exact <= result.total_length <= 1.05 * exact, seed
        # hunter 1 detours; the continuous spline clears the real cylinder plus the
        # vehicle radius (the 0.1 m margin absorbs cutting between samples)
        p1 = result.paths[0]
        knots = np.vstack([FIG5_STARTS[0], p1.waypoints, FIG5_GOALS[0]])
        pts = dense @ knots
        radial = np.hypot(pts[:, 0] - 2.5, pts[:, 1] - 2.5)
        assert radial.min() >= 0.5 + 0.25, seed
        assert result.iterations < PSOParams().max_iter


def test_fig6_all_hunters_optimised_still_feasible():
    result = plan_paths(FIG5_STARTS, FIG5_GOALS, [FIG6_CYL], np.random.default_rng(3), RAW)
    assert all(p.violation == 0.0 for p in result.paths)
    bound = sum(shortest_path_around_cylinders(s, g, inflate_all([FIG6_CYL]))
                for s, g in zip(FIG5_STARTS, FIG5_GOALS, strict=True))
    assert result.total_length <= 1.02 * bound


def test_same_seed_same_plan_other_seed_other_plan():
    a = plan_paths(FIG5_STARTS, FIG5_GOALS, [FIG6_CYL], np.random.default_rng(7))
    b = plan_paths(FIG5_STARTS, FIG5_GOALS, [FIG6_CYL], np.random.default_rng(7))
    c = plan_paths(FIG5_STARTS, FIG5_GOALS, [FIG6_CYL], np.random.default_rng(8))
    np.testing.assert_array_equal(a.paths[0].points, b.paths[0].points)
    assert not np.array_equal(a.paths[0].points, c.paths[0].points)


@pytest.mark.parametrize("obstacle", [Sphere((0.0, 0.0, 5.0), 1.0),
                                      Box((0.0, 0.0, 5.0), (0.6, 0.6, 2.0))])
def test_sphere_and_box_are_avoided(obstacle):
    start, goal = np.array([-5.0, 0.1, 5.0]), np.array([5.0, -0.1, 5.0])
    path = plan_path(start, goal, [obstacle], np.random.default_rng(0))
    assert path.violation == 0.0
    assert 10.0 < path.length < 11.5


def test_arena_bounds_the_waypoints():
    lo, hi = np.array([-10.0, -10.0, 0.0]), np.array([10.0, 10.0, 9.2])
    result = plan_paths(FIG5_STARTS, FIG5_GOALS, [FIG6_CYL], np.random.default_rng(1),
                        RAW, arena=(lo, hi))
    for p in result.paths:
        assert np.all(p.waypoints >= lo) and np.all(p.waypoints <= hi)


def test_unreachable_goal_reports_violation():
    sphere = Sphere((0.0, 0.0, 5.0), 1.0)
    params = PSOParams(max_iter=20)
    path = plan_path(np.array([-5.0, 0.0, 5.0]), np.array([0.0, 0.0, 5.0]), [sphere],
                     np.random.default_rng(0), params)
    assert path.violation > 0.0
    assert not path.feasible


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="differ"):
        plan_paths(np.zeros((2, 3)), np.zeros((3, 3)), [], np.random.default_rng(0))
    with pytest.raises(ValueError):
        PSOParams(n_particles=1)
