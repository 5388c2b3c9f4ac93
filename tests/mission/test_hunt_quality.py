"""Hunt quality on the shipped scenarios, in-process (lockstep, deterministic): numbers."""

from __future__ import annotations

import pytest

from mission.analysis.compare import RunSpec, execute_spec


def _run(tmp_path, scenario: str, seed: int = 1, strategy: str = "pso") -> dict:
    return execute_spec(
        RunSpec(scenario, strategy, seed, tmp_path / f"{scenario}-{strategy}-{seed}", plots=False)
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
    # measured 4.32 s against 3.88 s (4.08 unscaled in time, 3.74 with the 0.3 s jerk
    # window; 4.61 before intercepting)
    assert r["capture_time_s"] <= 1.15 * bound
    assert r["total_path_length_m"] <= 1.03 * r["lower_bound_m"]  # 28.17 / 27.98 m (was 29.38)
    assert r["capture_time_s"] - hold <= 1.2 * (bound - hold)  # flight 3.32 s / 2.88 s
    assert r["mean_tracking_error_m"] < 0.15  # tracks with velocity feed-forward
    # the early hunters re-aim at the last one's arrival and fly slower: RMS jerk 0.84
    # against flocking's 0.92 m/s^3 (each hunter on its own: 1.10)
    flocking = _run(tmp_path, "fig7", strategy="flocking")
    assert r["rms_jerk_m_s3"] < 0.95 * flocking["rms_jerk_m_s3"]


@pytest.mark.parametrize(
    ("scenario", "length_ratio", "capture_ratio"),
    [
        # measured (seed 1, time scaling 1.1, 0.7 s jerk window, PX4's integrator wind-up
        # taken off the feed-forward, the thrust's lag on the vertical one, obstacle margin
        # 0.25 m, 45 particles): fig4 0.979 / 3.50 s of 2.87 s; fig5 1.005 / 3.89 of 3.31;
        # fig6 1.012 / 3.93 of 3.31 (the bound round the pillar grown by the vehicle radius).
        # Unscaled: 0.979 / 3.41, 1.005 / 3.65, 1.012 / 3.72. Before the jerk-limited time
        # law and the vehicle-model feed-forward: 1.025 / 4.42 s, 1.033 / 3.79 s,
        # 1.059 / 4.14 s. The aim: 1.02 and 1.3.
        ("fig4", 1.0, 1.25),
        ("fig5", 1.014, 1.2),
        ("fig6", 1.02, 1.22),
    ],
)
def test_static_figures_end_on_the_vertices(tmp_path, scenario, length_ratio, capture_ratio):
    r = _run(tmp_path, scenario)
    assert r["captured"] and r["collisions"] == 0
    assert r["total_path_length_m"] <= length_ratio * r["lower_bound_m"]
    assert r["capture_time_s"] <= capture_ratio * r["capture_time_bound_s"]


def test_pso_flies_smoother_than_sliding_mode_on_fig5(tmp_path):
    # the time scaling's purpose (PSOStrategyConfig.time_scaling): RMS jerk 4.34 against
    # sliding mode's 5.19 m/s^3 (unscaled 5.63), still the faster capture (3.89 / 4.90 s)
    pso, smc = _run(tmp_path, "fig5"), _run(tmp_path, "fig5", strategy="sliding_mode")
    assert pso["rms_jerk_m_s3"] < 0.9 * smc["rms_jerk_m_s3"]
    assert pso["capture_time_s"] < smc["capture_time_s"] - 0.5


@pytest.mark.parametrize(
    ("scenario", "length_ratio"),
    [
        # attitude control (the GCS's cascade PI at 50 Hz), seed 1, measured before the time
        # scaling (0.7 s jerk window, obstacle margin 0.4 m; 5-seed means with it and the
        # moving-target synchronisation: 1.021 / 1.017 / 1.027 / 1.015): fig4 1.021 / 3.28 s
        # of 2.87 s; fig5 1.022 / 3.76 of 3.31; fig6 1.033 / 4.14 of 3.31; fig7 1.026 / 4.24
        # of 3.88 (0.3 s window: 1.024,
        # 1.028, 1.045, 1.030; with position control's 0.25 m margin fig6 1.038 / 4.64 s).
        # Before the tuning (gains 1/2/0.4, tilt 35 deg, no reference delay, yaw jumps):
        # 1.016 / 1.053 / 1.068 / 1.055.
        ("fig4", 1.03),
        ("fig5", 1.03),
        ("fig6", 1.04),
        ("fig7", 1.035),
    ],
)
def test_attitude_control_near_the_bound(tmp_path, scenario, length_ratio):
    r = execute_spec(
        RunSpec(scenario, "pso", 1, tmp_path / scenario, control="attitude", plots=False)
    )
    hold = 1.0  # the capture bound includes the 1 s hold
    assert r["captured"] and r["collisions"] == 0
    assert r["total_path_length_m"] <= length_ratio * r["lower_bound_m"]
    # flight time within 1.5 x the time-optimal one (measured 1.05-1.31 x)
    assert r["capture_time_s"] - hold <= 1.5 * (r["capture_time_bound_s"] - hold)
