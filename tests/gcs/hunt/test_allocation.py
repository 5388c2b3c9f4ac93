"""Hungarian vertex assignment: paper case, cosine vs distance, transposition, hysteresis."""

import numpy as np
import pytest

from gcs.hunt.allocation import (
    assign_vertices,
    assignment_cost,
    cost_matrix,
    reassign,
    solve_assignment,
)
from gcs.hunt.formation import formation_offsets, formation_vertices

FIG4_STARTS = np.array([(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 5)], dtype=float)
FIG4_TARGET = np.array([0.0, 0.0, 3.0])


@pytest.mark.parametrize("cost", ["cosine", "distance"])
def test_paper_starts_assign_agent_i_to_vertex_i(cost):
    vertices = formation_vertices(FIG4_TARGET, formation_offsets("tetrahedron", 4, 1.0))
    np.testing.assert_array_equal(assign_vertices(FIG4_STARTS, vertices, FIG4_TARGET, cost),
                                  [0, 1, 2, 3])


def test_cosine_cost_is_one_minus_cos():
    c = cost_matrix(np.array([[2.0, 0, 0], [0, 0, 5.0]]), np.array([[1.0, 0, 0], [0, 1.0, 1.0]]),
                    np.zeros(3), "cosine")
    np.testing.assert_allclose(c, [[0.0, 1.0], [1.0, 1.0 - np.sqrt(0.5)]], atol=1e-15)


def test_cosine_and_distance_costs_can_disagree():
    # agent 0 far out almost along +x, agent 1 close to the target exactly along +x.
    target = np.zeros(3)
    vertices = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    agents = np.array([[10.0, 0.1, 0.0], [0.5, 0.0, 0.0]])
    # angles: agent 1 is exactly aligned with +x, agent 0 slightly off: cosine gives
    # +x to agent 1. Distances: agent 0 would travel 11 m to -x, so distance gives +x to 0.
    np.testing.assert_array_equal(assign_vertices(agents, vertices, target, "cosine"), [1, 0])
    np.testing.assert_array_equal(assign_vertices(agents, vertices, target, "distance"), [0, 1])


@pytest.mark.parametrize("cost", ["cosine", "distance"])
def test_three_cycle_is_not_transposed(cost):
    target = np.array([1.0, -2.0, 5.0])
    off = formation_offsets("tetrahedron", 4)
    perm = np.array([1, 2, 0, 3])  # a 3-cycle: not its own inverse
    agents = target + 3.0 * off[perm]  # agent i sits beyond vertex perm[i]
    vertices = target + off
    got = assign_vertices(agents, vertices, target, cost)
    np.testing.assert_array_equal(got, perm)
    # the known bug: solving the transposed matrix yields the inverse permutation
    transposed = solve_assignment(cost_matrix(agents, vertices, target, cost).T)
    np.testing.assert_array_equal(transposed, np.argsort(perm))
    assert not np.array_equal(transposed, perm)


def test_agent_at_target_gives_no_nan():
    target = np.array([0.0, 0.0, 3.0])
    vertices = formation_vertices(target, formation_offsets("tetrahedron", 4))
    agents = FIG4_STARTS.copy()
    agents[2] = target
    c = cost_matrix(agents, vertices, target, "cosine")
    assert np.all(np.isfinite(c))
    np.testing.assert_array_equal(c[2], np.ones(4))
    np.testing.assert_array_equal(assign_vertices(agents, vertices, target), [0, 1, 2, 3])


def test_fewer_agents_than_vertices_and_too_many():
    target = np.zeros(3)
    vertices = formation_vertices(target, formation_offsets("cube", 8))
    agents = 4.0 * vertices[[5, 2, 7]]
    np.testing.assert_array_equal(assign_vertices(agents, vertices, target), [5, 2, 7])
    with pytest.raises(ValueError, match="cannot assign 9 agents to only 8 vertices"):
        assign_vertices(np.ones((9, 3)), vertices, target)


def test_unknown_cost_raises():
    with pytest.raises(ValueError, match="unknown assignment cost 'manhattan'"):
        cost_matrix(np.ones((1, 3)), np.ones((1, 3)), np.zeros(3), "manhattan")  # type: ignore


def _two_agents(angle_deg: float) -> np.ndarray:
    a = np.deg2rad(angle_deg)
    return 5.0 * np.array([[np.cos(a), np.sin(a), 0.0], [-np.cos(a), np.sin(a), 0.0]])


VERTS2 = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])


def test_reassign_without_current_returns_optimum():
    r = reassign(None, _two_agents(30.0), VERTS2, np.zeros(3))
    np.testing.assert_array_equal(r.assignment, [0, 1])
    assert r.switched


def test_reassign_keeps_current_for_small_gain():
    # swapped current assignment costs 2 (1 + cos 89.5 deg) vs optimum 2 (1 - cos 89.5)
    agents = _two_agents(89.5)
    r = reassign(np.array([1, 0]), agents, VERTS2, np.zeros(3), "cosine", 0.1, 0.05, 0.3)
    np.testing.assert_array_equal(r.assignment, [1, 0])
    assert not r.switched
    gain = 4.0 * np.cos(np.deg2rad(89.5))
    assert r.current_cost - r.best_cost == pytest.approx(gain)


def test_reassign_switches_for_large_gain():
    agents = _two_agents(80.0)  # gain 4 cos 80 = 0.69 > 0.1 * 2.35
    r = reassign(np.array([1, 0]), agents, VERTS2, np.zeros(3), "cosine", 0.1, 0.05, 0.3)
    np.testing.assert_array_equal(r.assignment, [0, 1])
    assert r.switched
    assert r.current_cost == pytest.approx(2.0 + 2.0 * np.cos(np.deg2rad(80.0)))


def test_lock_radius_keeps_captured_vertex():
    agents = np.array([[1.0, 0.2, 0.0], [1.0, -0.05, 0.0]])
    current = np.array([0, 1])  # agent 0 sits 0.2 m from its vertex +x
    # without a lock the optimum hands +x to agent 1 (2.06 m total vs 2.20 m)
    free = reassign(current, agents, VERTS2, np.zeros(3), "distance", 0.0, 0.01, 0.0)
    np.testing.assert_array_equal(free.assignment, [1, 0])
    assert free.switched
    locked = reassign(current, agents, VERTS2, np.zeros(3), "distance", 0.0, 0.01, 0.3)
    np.testing.assert_array_equal(locked.assignment, [0, 1])
    assert not locked.switched


def test_lock_reassigns_only_free_agents():
    target = np.zeros(3)
    vertices = formation_vertices(target, formation_offsets("tetrahedron", 4))
    agents = np.array([vertices[0] + 0.1, 4 * vertices[3], 4 * vertices[1], 4 * vertices[2]])
    r = reassign(np.array([0, 1, 2, 3]), agents, vertices, target, "cosine", 0.0, 0.01, 0.3)
    np.testing.assert_array_equal(r.assignment, [0, 3, 1, 2])
    assert r.switched


def test_reassign_invalid_current_is_replaced():
    r = reassign(np.array([0, 0]), _two_agents(30.0), VERTS2, np.zeros(3))
    np.testing.assert_array_equal(r.assignment, [0, 1])
    assert r.switched


def test_assignment_cost_sums_chosen_entries():
    c = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    assert assignment_cost(c, np.array([2, 0])) == 7.0
