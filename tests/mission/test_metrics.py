"""Recording and metrics on synthetic runs with known answers."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from gcs.hunt.formation import Formation
from gcs.hunt.obstacles import from_payload
from mission.analysis.metrics import compute_metrics, path_lengths, vertex_errors
from mission.analysis.recording import (
    CSV_COLUMNS,
    Recording,
    read_trajectories_csv,
    write_trajectories_csv,
)
from mission.scenario import find_scenario, load_scenario, scenario_from_dict
from protocol.payloads import Obstacle

FIG5_STARTS = np.array([(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 4)], dtype=float)
FIG4_STARTS = np.array([(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 5)], dtype=float)


def scenario(n: int = 2, *, target=None, obstacles=(), radius=0.3, hold_s=1.0):
    homes = [[float(3 * i), 0.0] for i in range(n)]
    return scenario_from_dict(
        {
            "name": "synthetic",
            "arena": {"bounds": {"lower": [-20, -20, 0], "upper": [20, 20, 20]}},
            "vehicles": {"count": n, "homes": homes, "starts": [[h[0], h[1], 2.0] for h in homes]},
            "target": target or {"motion": "static", "position": [0, 10, 5]},
            "obstacles": list(obstacles),
            "formation": {"shape": "spread"},
            "capture": {"radius": radius, "hold_s": hold_s},
        },
        "synthetic.toml",
    )


# ---------------------------------------------------------------------------------------------
# recording


def test_recording_grows_and_exposes_read_only_views():
    rec = Recording([1, 2], capacity=2)
    for k in range(5):
        rec.append(
            0.1 * k,
            "hunt",
            np.full((2, 3), k),
            np.zeros((2, 3)),
            None,
            ["OFFBOARD", "HOLD"],
            [0, 0, k],
        )
    assert len(rec) == 5 and rec.n_vehicles == 2
    assert rec.positions.shape == (5, 2, 3) and rec.times.shape == (5,)
    np.testing.assert_allclose(rec.positions[:, 0, 0], [0, 1, 2, 3, 4])
    assert np.isnan(rec.vertices).all()
    np.testing.assert_allclose(rec.targets[:, 2], [0, 1, 2, 3, 4])
    assert rec.modes[3] == ("OFFBOARD", "HOLD") and rec.phases == ["hunt"] * 5
    with pytest.raises(ValueError):
        rec.positions[0, 0, 0] = 9.0
    with pytest.raises(ValueError, match="time must not decrease"):
        rec.append(0.3, "hunt", np.zeros((2, 3)))
    rec.append(0.4, "hunt", np.zeros((2, 3)))  # the same time again is allowed
    assert len(rec) == 6
    with pytest.raises(ValueError, match=r"positions: expected shape \(2, 3\)"):
        rec.append(1.0, "hunt", np.zeros((3, 3)))
    with pytest.raises(ValueError, match="modes"):
        rec.append(1.0, "hunt", np.zeros((2, 3)), modes=["A"])
    with pytest.raises(ValueError, match="distinct"):
        Recording([1, 1])


def test_hunt_window_from_phase_or_mark():
    rec = Recording([1])
    for k, phase in enumerate(["takeoff", "to_start", "hunt", "hunt", "land"]):
        rec.append(float(k), phase, np.zeros((1, 3)))
    assert rec.hunt_start_t == 2.0 and rec.hunt_end_t == 4.0
    rec.mark_hunt_start(1.0)
    rec.mark_hunt_end(3.0)
    assert rec.hunt_start_t == 1.0 and rec.hunt_end_t == 3.0
    assert rec.hunt_mask().tolist() == [False, True, True, True, False]
    assert [e.kind for e in rec.events] == ["hunt_start", "hunt_end"]
    empty = Recording([1])
    assert empty.hunt_start_t is None and not empty.hunt_mask().any()


def test_trajectories_csv_columns_and_round_trip(tmp_path):
    rec = Recording([3, 7])
    rec.append(
        0.0,
        "to_start",
        [[0, 0, 0], [1, 1, 1]],
        [[0.5, 0, 0], [0, 0, 0]],
        None,
        ["TAKEOFF", "TAKEOFF"],
    )
    rec.append(
        0.5,
        "hunt",
        [[0.25, 0, 0], [1, 1, 1.5]],
        [[0.5, 0, 0], [0, 0, 1]],
        [[1, 2, 3], [4, 5, 6]],
        ["OFFBOARD", "OFFBOARD"],
    )
    path = write_trajectories_csv(rec, tmp_path / "trajectories.csv")
    with path.open() as f:
        rows = list(csv.reader(f))
    assert (
        tuple(rows[0])
        == CSV_COLUMNS
        == (
            "time",
            "vehicle",
            "x",
            "y",
            "z",
            "vx",
            "vy",
            "vz",
            "vertex_x",
            "vertex_y",
            "vertex_z",
            "mode",
            "phase",
        )
    )
    assert len(rows) == 1 + 2 * 2
    assert rows[1][:3] == ["0.000000", "3", "0.000000"] and rows[1][8] == "nan"
    assert rows[4][1] == "7" and rows[4][11:] == ["OFFBOARD", "hunt"]
    back = read_trajectories_csv(path)
    assert back.sysids == [3, 7]
    np.testing.assert_allclose(back.positions, rec.positions)
    np.testing.assert_allclose(back.vertices, rec.vertices, equal_nan=True)
    assert back.phases == rec.phases and back.modes == rec.modes


def test_hunt_obstacle_conversion():
    c = from_payload(Obstacle.cylinder("c", 1, 2, 0.5, 10, base_z=1))
    assert (c.center, c.radius, c.base, c.height) == ((1.0, 2.0), 0.5, 1.0, 10.0)
    s = from_payload(Obstacle.sphere("s", (1, 2, 3), 2))
    assert (s.center, s.radius) == ((1.0, 2.0, 3.0), 2.0)
    b = from_payload(Obstacle.box("b", (1, 2, 3), (1, 1, 2)))
    assert (b.center, b.half_sizes) == ((1.0, 2.0, 3.0), (1.0, 1.0, 2.0))


# ---------------------------------------------------------------------------------------------
# metrics


def straight_run(sc, starts, goals, *, duration=4.0, total=10.0, dt=0.1, pre=True, target=None):
    """Hunters fly straight from starts to goals in ``duration`` s, then hover on them."""
    n = len(starts)
    rec = Recording(sc.sysids, sc.world.obstacles, sc.world.bounds)
    t = 0.0
    if pre:  # a flight to the start that must not count
        for k in range(10):
            rec.append(t, "to_start", starts + np.array([0, 0, -2.0 + 0.2 * k]))
            t = round(t + dt, 10)
        rec.mark_hunt_start(t)
    t0 = t
    for k in range(int(round(total / dt)) + 1):
        tk = t0 + k * dt
        f = min(k * dt / duration, 1.0)
        rec.append(
            tk,
            "hunt",
            starts + (goals - starts) * f,
            np.zeros((n, 3)),
            goals,
            ["OFFBOARD"] * n,
            target,
        )
    return rec


def test_path_length_exact_for_straight_lines():
    sc = scenario(2, hold_s=0.5)
    starts = np.array([[0.0, 0, 2], [3, 0, 2]])
    goals = np.array([[3.0, 4, 2], [3, 0, 7]])
    rec = straight_run(sc, starts, goals)
    m = compute_metrics(rec, sc)
    assert m.path_length_m[1] == pytest.approx(5.0, abs=1e-12)
    assert m.path_length_m[2] == pytest.approx(5.0, abs=1e-12)
    assert m.total_path_length_m == pytest.approx(10.0, abs=1e-12)
    assert m.lower_bound_m == pytest.approx(10.0, abs=1e-12)
    assert m.lower_bound_exact and m.lower_bound_note.startswith("straight lines")
    assert m.final_vertex_error_m == {1: pytest.approx(0.0), 2: pytest.approx(0.0)}
    assert m.hunt_start_t == pytest.approx(1.0)


def test_capture_time_exact_for_a_constructed_approach():
    # each hunter's vertex error falls linearly from 5 m to 0 over 4 s (speed 1.25 m/s):
    # within 0.3 m from t = 4 - 0.3/1.25 = 3.76 s; first frame at 3.8 s; hold 1 s -> 4.8 s
    sc = scenario(2, radius=0.3, hold_s=1.0)
    starts = np.array([[0.0, 0, 2], [3, 0, 2]])
    goals = starts + np.array([[0.0, 5, 0], [0, 0, 5]])
    rec = straight_run(sc, starts, goals, duration=4.0, total=10.0)
    m = compute_metrics(rec, sc)
    assert m.captured
    assert m.capture_began_s == pytest.approx(3.8, abs=1e-9)
    assert m.capture_time_s == pytest.approx(4.8, abs=1e-9)
    # path counted to the capture frame: the full 5 m each (hovering after 4 s)
    assert m.total_path_length_m == pytest.approx(10.0, abs=1e-9)


def test_leaving_the_radius_restarts_the_hold():
    sc = scenario(1, radius=0.5, hold_s=1.0)
    rec = Recording(sc.sysids)
    goal = np.array([[0.0, 0.0, 5.0]])
    errors = [3, 2, 1, 0.4, 0.3, 0.2, 0.9, 0.2, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
    for k, e in enumerate(errors):
        rec.append(0.25 * k, "hunt", goal + [[e, 0, 0]], None, goal)
    m = compute_metrics(rec, sc)
    # first run 0.75..1.25 s (too short), second from 1.75 s; held 1 s at 2.75 s
    assert m.capture_began_s == pytest.approx(1.75)
    assert m.capture_time_s == pytest.approx(2.75)
    np.testing.assert_allclose(vertex_errors(rec)[:, 0], errors)


def test_not_captured_and_nan_vertices_never_capture():
    sc = scenario(2, radius=0.3, hold_s=0.0)
    starts = np.array([[0.0, 0, 2], [3, 0, 2]])
    goals = starts + np.array([[0.0, 3, 0], [0, 0, 4]])
    rec = Recording(sc.sysids)
    for k in range(11):
        f = k / 10
        vertices = goals.copy()
        vertices[1] = np.nan  # hunter 2 never gets a vertex
        rec.append(0.1 * k, "hunt", starts + (goals - starts) * f, None, vertices)
    m = compute_metrics(rec, sc)
    assert not m.captured and m.capture_time_s is None and m.capture_began_s is None
    assert m.total_path_length_m == pytest.approx(7.0)  # the whole hunt counted
    assert m.final_vertex_error_m[1] == pytest.approx(0.0) and m.final_vertex_error_m[2] is None
    assert m.mean_tracking_error_m is None


def test_hold_zero_captures_at_the_first_frame_within():
    sc = scenario(1, radius=0.3, hold_s=0.0)
    rec = Recording(sc.sysids)
    for k, e in enumerate([2.0, 1.0, 0.3, 0.1]):
        rec.append(10.0 + k, "hunt", [[e, 0, 5]], None, [[0, 0, 5]])
    m = compute_metrics(rec, sc)
    assert m.capture_time_s == pytest.approx(2.0) and m.capture_began_s == pytest.approx(2.0)
    assert m.total_path_length_m == pytest.approx(1.7)


def test_path_length_bridges_missing_positions():
    p = np.array([[[0.0, 0, 0]], [[np.nan] * 3], [[3.0, 4, 0]], [[3.0, 4, 1]]])
    np.testing.assert_allclose(path_lengths(p), [6.0])
    np.testing.assert_allclose(path_lengths(p[:1]), [0.0])


@pytest.mark.parametrize(
    ("name", "starts", "target", "expected"),
    [
        ("fig4", FIG4_STARTS, (0, 0, 3), 17.44),
        ("fig5", FIG5_STARTS, (0, 0, 8), 24.05),
        # round the pillar grown by the 0.25 m vehicle radius (24.14 round the bare one)
        ("fig6", FIG5_STARTS, (0, 0, 8), 24.25),
    ],
)
def test_lower_bounds_of_the_paper_figures(name, starts, target, expected):
    sc = load_scenario(find_scenario(name))
    goals = Formation("tetrahedron", 1.0).vertices(np.array(target, dtype=float), 4)  # i -> V_i
    rec = straight_run(sc, starts, goals, target=target)
    m = compute_metrics(rec, sc)
    assert m.lower_bound_m == pytest.approx(expected, abs=0.01)
    assert m.lower_bound_exact
    if name == "fig6":
        assert m.lower_bound_note.startswith("exact shortest paths")
        assert m.lower_bound_m > m.total_path_length_m  # the straight lines hit the pillar
        assert m.min_obstacle_clearance_m < 0.0
    else:
        assert m.lower_bound_m == pytest.approx(m.total_path_length_m, abs=1e-9)


def test_lower_bound_without_recorded_vertices_uses_the_formation():
    sc = load_scenario(find_scenario("fig6"))
    rec = Recording(sc.sysids, sc.world.obstacles, sc.world.bounds)
    for k in range(3):
        rec.append(0.1 * k, "hunt", FIG5_STARTS, target=[0, 0, 8])
    m = compute_metrics(rec, sc)
    assert m.lower_bound_m == pytest.approx(24.25, abs=0.01)
    assert "formation" in m.lower_bound_note
    assert not m.captured


def test_lower_bound_falls_back_to_straight_lines_for_other_obstacles():
    sc = load_scenario(find_scenario("moving_obstacles"))
    goals = Formation("tetrahedron", 1.0).vertices(np.array([0.0, 0, 8]), 4)
    m = compute_metrics(straight_run(sc, FIG5_STARTS, goals), sc)
    assert m.lower_bound_m == pytest.approx(24.05, abs=0.01)
    assert not m.lower_bound_exact
    assert "straight lines" in m.lower_bound_note and "ignored" in m.lower_bound_note


def test_min_separation_exact():
    sc = scenario(2)
    rec = Recording(sc.sysids)
    # hunter 1 crosses x = 0..4 at y = 0, hunter 2 sits at (2, 1.5, 2): closest 1.5 m at x = 2
    for k in range(9):
        rec.append(0.5 * k, "hunt", [[0.5 * k, 0, 2], [2, 1.5, 2]])
    m = compute_metrics(rec, sc)
    assert m.min_separation_m == pytest.approx(1.5, abs=1e-12)
    assert compute_metrics(Recording([1]), scenario(1)).min_separation_m is None


def test_min_obstacle_clearance_centre_to_surface():
    obstacles = [
        {"id": "pillar", "kind": "cylinder", "centre": [0, 5], "radius": 0.5, "height": 10},
        {"id": "ball", "kind": "sphere", "centre": [10, 10, 5], "radius": 1.0},
    ]
    sc = scenario(2, obstacles=obstacles)
    rec = Recording(sc.sysids, sc.world.obstacles, sc.world.bounds)
    rec.append(0.0, "hunt", [[0, 2, 5], [10, 13, 5]])  # 2.5 m from pillar, 2.0 from ball
    rec.append(1.0, "hunt", [[0, 3, 5], [10, 12.2, 5]])  # 1.5 m, 1.2 m
    rec.append(2.0, "hunt", [[0, 2, 5], [10, 13, 5]])
    m = compute_metrics(rec, sc)
    assert m.min_obstacle_clearance_m == pytest.approx(1.2, abs=1e-12)
    assert compute_metrics(rec, scenario(2)).min_obstacle_clearance_m == pytest.approx(1.2)
    no_obstacles = Recording([1, 2])
    no_obstacles.append(0.0, "hunt", [[0, 0, 1], [5, 0, 1]])
    assert compute_metrics(no_obstacles, scenario(2)).min_obstacle_clearance_m is None


def test_clearance_follows_a_moving_obstacle():
    obstacles = [
        {
            "id": "ball",
            "kind": "sphere",
            "centre": [-5, 0, 5],
            "radius": 1.0,
            "velocity": [1.0, 0, 0],
        }
    ]
    sc = scenario(2, obstacles=obstacles)
    rec = Recording(sc.sysids, sc.world.obstacles, sc.world.bounds)
    # a static hunter at (0, 2, 5): the ball passes under it at t = 5 (centre 2 m away)
    for k in range(11):
        rec.append(float(k), "hunt", [[0, 2, 5], [0, -8, 5]])
    m = compute_metrics(rec, sc)
    assert m.min_obstacle_clearance_m == pytest.approx(1.0, abs=1e-12)


def test_mean_tracking_error_for_a_moving_target():
    target = {"motion": "circle", "centre": [0, 0, 8], "radius": 4, "speed": 0.1}
    sc = scenario(1, target=target, radius=0.3, hold_s=0.5)
    rec = Recording(sc.sysids)
    for k in range(20):
        e = max(2.0 - 0.5 * k, 0.0) if k < 8 else 0.1  # within from k = 4, capture at k = 6
        rec.append(0.25 * k, "hunt", [[e, 0, 5]], None, [[0, 0, 5]])
    m = compute_metrics(rec, sc)
    assert m.capture_time_s == pytest.approx(1.5)
    # after the capture frame (k = 6): errors 0 (k = 7) then 0.1 for k = 8..19
    assert m.mean_tracking_error_m == pytest.approx((0.0 + 12 * 0.1) / 13)
    static = scenario(1, radius=0.3, hold_s=0.5)
    assert compute_metrics(rec, static).mean_tracking_error_m is None


def test_empty_hunt():
    sc = scenario(2)
    m = compute_metrics(Recording(sc.sysids), sc)
    assert not m.captured and m.total_path_length_m == 0.0
    assert m.path_length_m == {1: 0.0, 2: 0.0} and m.lower_bound_m is None


def test_metrics_of_a_long_recording_with_moving_obstacles():
    # 4500 frames against moving obstacles (how fast is a benchmark's business, not a test's)
    sc = load_scenario(find_scenario("moving_obstacles"))
    goals = Formation("tetrahedron", 1.0).vertices(np.array([0.0, 0, 8]), 4)
    rec = straight_run(sc, FIG5_STARTS, goals, total=90.0, dt=0.02)
    m = compute_metrics(rec, sc)
    assert m.captured and math.isfinite(m.min_obstacle_clearance_m)


# ---------------------------------------------------------------------------------------------
# capture-time bound and jerk


def test_min_travel_time_rest_to_rest():
    from mission.analysis.metrics import min_travel_time

    # v_max 5, a_max 5: v_max reached beyond d = v**2 / a = 5 m
    np.testing.assert_allclose(
        min_travel_time(np.array([0.0, 1.25, 4.36, 5.0, 10.0, 20.0]), 5.0, 5.0),
        [0.0, 1.0, 2.0 * math.sqrt(4.36 / 5.0), 2.0, 3.0, 5.0],
        atol=1e-12,
    )
    assert float(min_travel_time(4.36, 5.0, 5.0)) == pytest.approx(1.8676, abs=1e-4)


def test_capture_time_bound_static_target_is_the_slowest_hunter_plus_hold():
    sc = scenario(2, hold_s=0.5)  # v_max 5, a_max 5
    starts = np.array([[0.0, 0, 2], [3, 0, 2]])
    goals = np.array([[0.0, 1.25, 2], [3, 0, 12]])  # 1.25 m (1.0 s) and 10 m (3.0 s)
    m = compute_metrics(straight_run(sc, starts, goals), sc)
    assert m.capture_time_bound_s == pytest.approx(3.0 + 0.5, abs=1e-12)


def test_capture_time_bound_of_fig4():
    sc = load_scenario(find_scenario("fig4"))
    goals = Formation("tetrahedron", 1.0).vertices(np.array([0.0, 0, 3]), 4)
    m = compute_metrics(straight_run(sc, FIG4_STARTS, goals, target=(0, 0, 3)), sc)
    d = np.linalg.norm(goals - FIG4_STARTS, axis=1)  # 4.36 m each, never at v_max
    assert m.capture_time_bound_s == pytest.approx(2.0 * math.sqrt(d.max() / 5.0) + 1.0, abs=1e-9)
    assert m.capture_time_bound_s == pytest.approx(2.87, abs=0.01)


def test_capture_time_bound_of_a_moving_target_is_an_intercept_time():
    # the vertex runs away along x at 1 m/s from 5 m: reachable at T when
    # (5 + T) / 5 + 5 / 5 <= T, i.e. T = 2.5 s; plus the 1 s hold
    target = {"motion": "circle", "centre": [0, 0, 8], "radius": 4, "speed": 0.1}
    sc = scenario(1, target=target, radius=0.3, hold_s=1.0)
    rec = Recording(sc.sysids)
    for k in range(60):
        t = 0.1 * k
        rec.append(t, "hunt", [[0.0, 0, 5]], None, [[5.0 + t, 0, 5]])
    m = compute_metrics(rec, sc)
    assert m.capture_time_bound_s == pytest.approx(2.5 + 1.0, abs=1e-9)
    short = Recording(sc.sysids)  # the recording ends before the vertex can be reached
    for k in range(20):
        short.append(0.1 * k, "hunt", [[0.0, 0, 5]], None, [[5.0 + 0.1 * k, 0, 5]])
    assert compute_metrics(short, sc).capture_time_bound_s is None


def test_rms_jerk_exact_for_a_cubic_and_at_rest():
    # hunter 1: x = t**3 (jerk 6 m/s^3), hunter 2 at rest; 20 Hz samples over 2 s of hunt;
    # a violent flight to the start before the hunt does not count
    sc = scenario(2)
    rec = Recording(sc.sysids)
    for k in range(10):
        rec.append(0.05 * k, "to_start", [[(-1) ** k * 3.0, 0, 0], [0, 0, k]])
    rec.mark_hunt_start(0.5)
    for k in range(41):
        t = 0.05 * k
        rec.append(0.5 + t, "hunt", [[t**3, 0, 5], [3.0, 0, 2]], None, None)
    m = compute_metrics(rec, sc)
    assert m.rms_jerk_by_vehicle_m_s3[1] == pytest.approx(6.0, abs=1e-6)
    assert m.rms_jerk_by_vehicle_m_s3[2] == pytest.approx(0.0, abs=1e-9)
    assert m.rms_jerk_m_s3 == pytest.approx(math.sqrt((36.0 + 0.0) / 2.0), abs=1e-6)


def test_rms_jerk_of_a_sine_and_too_short_a_hunt():
    # x = sin(w t), w = 1 rad/s, sampled at the jerk step: the third difference of a sine
    # over h is exactly (2 sin(w h / 2))**3 / h**3 times a shifted cosine
    from mission.analysis.metrics import JERK_STEP_S, jerk

    h = JERK_STEP_S
    t = h * np.arange(200)
    p = np.zeros((t.size, 1, 3))
    p[:, 0, 0] = np.sin(t)
    j = jerk(t, p)
    gain = (2.0 * math.sin(h / 2.0)) ** 3 / h**3
    expected = gain * np.abs(np.cos(t[:-3] + 1.5 * h))
    np.testing.assert_allclose(j[:, 0], expected, atol=1e-9)
    sc = scenario(1)
    rec = Recording(sc.sysids)
    for k in range(10):  # 0.45 s: fewer than four grid points
        rec.append(0.05 * k, "hunt", [[k, 0, 5]], None, None)
    m = compute_metrics(rec, sc)
    assert m.rms_jerk_m_s3 is None and m.rms_jerk_by_vehicle_m_s3 == {1: None}
