"""Vertex assignment: Hungarian algorithm (paper section 2.1, eq. 2) and hysteresis.

Cost matrix ``C[i, j]``: rows are agents, columns are vertices, and the
returned assignment is ``assignment[i] = vertex index of agent i``. (Feeding
the transposed matrix to ``linear_sum_assignment`` returns the inverse
permutation, which is only right when the permutation is its own inverse.)

Costs:

- ``"cosine"``: ``1 - cos(theta_ij)``, theta the angle between the agent's and
  the vertex's direction seen from the target. The paper writes "minimise
  C = cos(theta_ij)"; minimising cosines would send every hunter to the vertex
  farthest in angle. The intent, minimal trajectory crossing, is maximal
  alignment, i.e. minimise ``1 - cos`` (equivalently maximise the sum of
  cosines; the offset of 1 only keeps costs non-negative). An agent (or a
  vertex) exactly at the target has no direction: its cosines are taken as 0,
  so it is indifferent between vertices (no NaN).
- ``"distance"``: Euclidean distance between agent and vertex.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.optimize import linear_sum_assignment

CostName = Literal["cosine", "distance"]
_EPS = 1e-12


def _unit_rows(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    out = np.zeros_like(v)
    np.divide(v, norm, out=out, where=norm > _EPS)
    return out


def cost_matrix(
    agents: np.ndarray, vertices: np.ndarray, target: np.ndarray, cost: CostName = "cosine"
) -> np.ndarray:
    """Cost ``C`` (n_agents, n_vertices): rows agents, columns vertices."""
    agents = np.asarray(agents, dtype=float).reshape(-1, 3)
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 3)
    if cost == "cosine":
        t = np.asarray(target, dtype=float).reshape(3)
        a = _unit_rows(agents - t)
        v = _unit_rows(vertices - t)
        return 1.0 - a @ v.T
    if cost == "distance":
        return np.linalg.norm(agents[:, None, :] - vertices[None, :, :], axis=2)
    raise ValueError(f"unknown assignment cost {cost!r}; expected 'cosine' or 'distance'")


def _check_sizes(n_agents: int, n_vertices: int) -> None:
    if n_agents > n_vertices:
        raise ValueError(
            f"cannot assign {n_agents} agents to only {n_vertices} vertices"
        )


def solve_assignment(costs: np.ndarray) -> np.ndarray:
    """Optimal assignment for a cost matrix (rows agents): ``out[i]`` = column of row i."""
    costs = np.asarray(costs, dtype=float)
    _check_sizes(*costs.shape)
    rows, cols = linear_sum_assignment(costs)
    out = np.empty(costs.shape[0], dtype=np.intp)
    out[rows] = cols
    return out


def assignment_cost(costs: np.ndarray, assignment: np.ndarray) -> float:
    """Total cost of ``assignment`` (``assignment[i]`` = vertex of agent i)."""
    assignment = np.asarray(assignment, dtype=np.intp)
    return float(np.asarray(costs)[np.arange(assignment.size), assignment].sum())


def assign_vertices(
    agents: np.ndarray, vertices: np.ndarray, target: np.ndarray, cost: CostName = "cosine"
) -> np.ndarray:
    """Optimal vertex for every agent: ``assignment[i]`` = vertex index of agent i.

    ``agents`` (n, 3), ``vertices`` (m, 3) with m >= n, ``target`` (3,).
    """
    return solve_assignment(cost_matrix(agents, vertices, target, cost))


@dataclass(frozen=True)
class Reassignment:
    """Result of :func:`reassign`: the assignment to use and whether it changed."""

    assignment: np.ndarray
    switched: bool
    current_cost: float
    best_cost: float


def reassign(
    current: np.ndarray | None,
    agents: np.ndarray,
    vertices: np.ndarray,
    target: np.ndarray,
    cost: CostName = "cosine",
    margin_rel: float = 0.1,
    margin_abs: float = 0.05,
    lock_radius: float = 0.3,
) -> Reassignment:
    """Online re-assignment with hysteresis (the remedy for the paper's Fig. 7 waviness).

    Agents within ``lock_radius`` (m) of their current vertex keep it (capture
    lock). The remaining agents are optimally re-assigned among the remaining
    vertices; the result replaces ``current`` only if its total cost (all
    agents) beats the current total by more than
    ``max(margin_abs, margin_rel * current_total)``. With no valid current
    assignment (None, or a size mismatch) the optimum is returned, ``switched``
    True. Pure: returns a new value.
    """
    agents = np.asarray(agents, dtype=float).reshape(-1, 3)
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 3)
    costs = cost_matrix(agents, vertices, target, cost)
    n = agents.shape[0]
    valid = (
        current is not None
        and np.asarray(current).shape == (n,)
        and np.all((np.asarray(current) >= 0) & (np.asarray(current) < vertices.shape[0]))
        and np.unique(np.asarray(current)).size == n
    )
    if not valid:
        best = solve_assignment(costs)
        total = assignment_cost(costs, best)
        return Reassignment(best, True, float("inf"), total)

    cur = np.asarray(current, dtype=np.intp).copy()
    cur_total = assignment_cost(costs, cur)
    locked = np.linalg.norm(agents - vertices[cur], axis=1) <= lock_radius
    free_agents = np.flatnonzero(~locked)
    free_vertices = np.setdiff1d(np.arange(vertices.shape[0]), cur[locked])
    candidate = cur.copy()
    if free_agents.size:
        sub = solve_assignment(costs[np.ix_(free_agents, free_vertices)])
        candidate[free_agents] = free_vertices[sub]
    best_total = assignment_cost(costs, candidate)
    margin = max(margin_abs, margin_rel * abs(cur_total))
    if best_total < cur_total - margin and not np.array_equal(candidate, cur):
        return Reassignment(candidate, True, cur_total, best_total)
    return Reassignment(cur, False, cur_total, best_total)
