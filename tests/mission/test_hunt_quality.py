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
    # measured 4.18 s / 3.31 s on seed 2 (the S-curve time law: 3.79 s)
    assert r["capture_time_s"] <= 1.3 * r["capture_time_bound_s"]
    assert r["total_path_length_m"] <= 1.06 * r["lower_bound_m"]  # measured 25.2 / 24.1 m
    assert r["min_obstacle_clearance_m"] > 0.5  # centre to surface; vehicle radius 0.25 m
    assert r["min_separation_m"] > 2.0


def test_fig7_intercepts_the_circling_target(tmp_path):
    # before: 31.4 m (1.12 x the bound), captured at 6.5 s (chasing the vertex)
    r = _run(tmp_path, "fig7")
    bound = r["capture_time_bound_s"]  # the time-optimal intercept plus the 1 s hold
    assert r["captured"] and r["collisions"] == 0
    # measured 4.56 s against 3.88 s (the aim 1.2 x; S-curve time law 4.32 s, 4.61
    # before intercepting). Capture less the hold is no longer the flight time: the
    # minimum-jerk law's slow last tenths of a metre overlap the hold.
    assert r["capture_time_s"] <= 1.2 * bound
    assert r["total_path_length_m"] <= 1.03 * r["lower_bound_m"]  # 28.21 / 27.98 m (was 29.38)
    assert r["mean_tracking_error_m"] < 0.15  # tracks with velocity feed-forward
    # the early hunters re-aim at the last one's arrival and fly slower: RMS jerk 0.65
    # against flocking's 0.92 m/s^3 (S-curve 0.84, each hunter on its own: 1.10)
    flocking = _run(tmp_path, "fig7", strategy="flocking")
    assert r["rms_jerk_m_s3"] < 0.8 * flocking["rms_jerk_m_s3"]


@pytest.mark.parametrize(
    ("scenario", "length_ratio", "capture_ratio"),
    [
        # measured (seed 1, the minimum-jerk time law 1.2 s over the time-optimal flight,
        # PX4's integrator wind-up taken off the feed-forward, the thrust's lag on the
        # vertical one, obstacle margin 0.25 m, 45 particles): fig4 0.990 / 3.70 s of 2.87 s;
        # fig5 1.005 / 4.13 of 3.31; fig6 1.013 / 4.13 of 3.31 (the bound round the pillar
        # grown by the vehicle radius). With the S-curve (0.7 s window) at time scaling 1.1:
        # 0.979 / 3.50, 1.005 / 3.89, 1.012 / 3.93. Before the jerk-limited time law and the
        # vehicle-model feed-forward: 1.025 / 4.42 s, 1.033 / 3.79 s, 1.059 / 4.14 s. The
        # issue's aim: 1.02 and 1.3.
        ("fig4", 1.0, 1.3),
        ("fig5", 1.014, 1.27),
        ("fig6", 1.02, 1.27),
    ],
)
def test_static_figures_end_on_the_vertices(tmp_path, scenario, length_ratio, capture_ratio):
    r = _run(tmp_path, scenario)
    assert r["captured"] and r["collisions"] == 0
    assert r["total_path_length_m"] <= length_ratio * r["lower_bound_m"]
    assert r["capture_time_s"] <= capture_ratio * r["capture_time_bound_s"]


@pytest.mark.parametrize(("scenario", "baseline"),
                         [("fig4", "sliding_mode"), ("fig5", "flocking"), ("fig5", "sliding_mode")])
def test_pso_flies_smoother_than_the_baseline_and_captures_first(tmp_path, scenario, baseline):
    # the minimum-jerk time law's purpose (PSOStrategyConfig.min_jerk_extra_s), measured:
    # fig4 RMS jerk 3.36 against sliding mode's 3.66 m/s^3 (S-curve 5.80), fig5 2.83 against
    # flocking's 2.93 and sliding mode's 5.19 (S-curve 4.11); capture 3.70 s against 4.80,
    # 4.13 against 5.76 and 4.90
    pso, other = _run(tmp_path, scenario), _run(tmp_path, scenario, strategy=baseline)
    assert pso["rms_jerk_m_s3"] < other["rms_jerk_m_s3"]
    assert pso["capture_time_s"] < other["capture_time_s"] - 0.5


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
