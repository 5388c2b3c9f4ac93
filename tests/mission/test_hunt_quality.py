"""Hunt quality on the shipped scenarios, in-process (lockstep, deterministic): numbers."""

from __future__ import annotations

import pytest

from mission.analysis.compare import RunSpec, execute_spec


def _run(tmp_path, scenario: str, seed: int = 1, strategy: str = "pso") -> dict:
    return execute_spec(
        RunSpec(scenario, strategy, seed, tmp_path / f"{scenario}-{seed}", plots=False)
    )


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_moving_obstacles_captured_without_collision(tmp_path, seed):
    # before: never captured, 111-272 m flown (a replan on every tick as the obstacles moved)
    r = _run(tmp_path, "moving_obstacles", seed)
    assert r["captured"] and r["collisions"] == 0
    assert r["capture_time_s"] <= 1.25 * r["capture_time_bound_s"]  # measured 3.79 s / 3.31 s
    assert r["total_path_length_m"] <= 1.06 * r["lower_bound_m"]  # measured 25.2 / 24.1 m
    assert r["min_obstacle_clearance_m"] > 0.5  # centre to surface; vehicle radius 0.25 m
    assert r["min_separation_m"] > 2.0


def test_fig7_intercepts_the_circling_target(tmp_path):
    # before: 31.4 m (1.12 x the bound), captured at 6.5 s (chasing the vertex)
    r = _run(tmp_path, "fig7")
    bound, hold = r["capture_time_bound_s"], 1.0  # the bound includes the 1 s hold
    assert r["captured"] and r["collisions"] == 0
    assert r["capture_time_s"] <= 1.2 * bound  # measured 4.61 s against 3.88 s
    assert r["total_path_length_m"] <= 1.06 * r["lower_bound_m"]  # measured 29.38 / 27.98 m
    assert r["capture_time_s"] - hold <= 1.3 * (bound - hold)  # flight 3.61 s / 2.88 s
    assert r["mean_tracking_error_m"] < 0.15  # tracks with velocity feed-forward
