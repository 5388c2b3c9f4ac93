"""Run report (fields, types, JSON), the comparison table, and the PNG plots."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gcs.hunt.formation import Formation
from mission.analysis.metrics import compute_metrics
from mission.analysis.plots import plot_all
from mission.analysis.recording import Recording
from mission.analysis.report import (
    REPORT_FIELDS,
    VEHICLE_FIELDS,
    build_report,
    format_table,
    report_json,
    write_report_json,
)
from mission.scenario import find_scenario, load_scenario
from protocol.payloads import VehicleTruth

FIG5_STARTS = np.array([(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 4)], dtype=float)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def run(name: str, *, hunt_s: float = 20.0, dt: float = 0.05) -> Recording:
    """A synthetic run of a shipped 4-hunter scenario: take-off to the starts, then a curved
    approach to the tetrahedron around the (possibly moving) target, then tracking."""
    sc = load_scenario(find_scenario(name))
    world = sc.world_description()
    rec = Recording.from_scenario(sc)
    homes = np.column_stack([np.array(sc.vehicles.homes), np.zeros(4)])
    t = 0.0
    for k in range(40):
        rec.append(t, "to_start", homes + (FIG5_STARTS - homes) * (k / 39), modes=["OFFBOARD"] * 4)
        t = round(t + dt, 10)
    rec.mark_hunt_start(t)
    state = world.target.start()
    offsets = Formation("tetrahedron", 1.0).offsets(4)
    for k in range(int(hunt_s / dt)):
        tk = t + k * dt
        state = world.target.advance(state, tk, rec.positions[-1])
        target = np.array(state.position)
        goals = target + offsets
        f = min(k * dt / 5.0, 1.0)
        bend = np.sin(np.pi * f) * np.array([0.0, 0.0, 1.0])
        pos = FIG5_STARTS + (goals - FIG5_STARTS) * f + bend
        rec.append(tk, "hunt", pos, np.zeros((4, 3)), goals, ["OFFBOARD"] * 4, target)
    return rec


def test_report_has_exactly_the_fields_with_the_right_types(tmp_path):
    sc = load_scenario(find_scenario("fig6"))
    rec = run("fig6")
    truth = {1: (0.4, False, 0), 2: (1.1, True, 2)}  # 3 and 4 unknown
    report = build_report(sc, rec, wall_time_s=3.25, truth=truth)
    assert tuple(report) == REPORT_FIELDS
    assert set(REPORT_FIELDS) == {
        "scenario",
        "strategy",
        "control",
        "speed_factor",
        "seed",
        "captured",
        "capture_time_s",
        "total_path_length_m",
        "lower_bound_m",
        "capture_time_bound_s",
        "vehicles",
        "min_separation_m",
        "min_obstacle_clearance_m",
        "collisions",
        "downwash_exposure_s",
        "mean_tracking_error_m",
        "rms_jerk_m_s3",
        "wall_time_s",
    }
    path = write_report_json(report, tmp_path / "report.json")
    back = json.loads(path.read_text())
    assert back == report
    assert path.read_text().startswith('{\n  "scenario": "fig6"')  # indent 2
    assert (back["scenario"], back["strategy"], back["control"]) == ("fig6", "pso", "position")
    assert isinstance(back["speed_factor"], float) and back["speed_factor"] == 4.0
    assert isinstance(back["seed"], int) and back["seed"] == 1
    assert back["captured"] is True
    assert isinstance(back["capture_time_s"], float)
    for key in (
        "total_path_length_m",
        "lower_bound_m",
        "min_separation_m",
        "min_obstacle_clearance_m",
        "downwash_exposure_s",
        "capture_time_bound_s",
        "rms_jerk_m_s3",
        "wall_time_s",
    ):
        assert isinstance(back[key], float), key
    # the shortest paths with the pillar grown by the 0.25 m vehicle radius (24.14 bare)
    assert back["lower_bound_m"] == pytest.approx(24.25, abs=0.01)
    assert back["mean_tracking_error_m"] is None  # static target
    assert back["collisions"] == 2 and isinstance(back["collisions"], int)
    assert back["downwash_exposure_s"] == pytest.approx(1.5)
    assert [v["sysid"] for v in back["vehicles"]] == [1, 2, 3, 4]
    for v in back["vehicles"]:
        assert tuple(v) == VEHICLE_FIELDS
        assert isinstance(v["path_length_m"], float) and v["path_length_m"] > 0
        assert isinstance(v["final_vertex_error_m"], float)
        assert isinstance(v["downwash_exposure_s"], float)
        assert isinstance(v["collided"], bool)
        assert isinstance(v["rms_jerk_m_s3"], float) and v["rms_jerk_m_s3"] > 0
    assert [v["collided"] for v in back["vehicles"]] == [False, True, False, False]
    assert [v["downwash_exposure_s"] for v in back["vehicles"]] == [0.4, 1.1, 0.0, 0.0]
    m = compute_metrics(rec, sc)
    assert back["total_path_length_m"] == pytest.approx(m.total_path_length_m)
    assert sum(v["path_length_m"] for v in back["vehicles"]) == pytest.approx(
        back["total_path_length_m"]
    )


def test_report_nulls_and_vehicle_truth_objects(tmp_path):
    sc = load_scenario(find_scenario("fig7"))
    rec = Recording.from_scenario(sc)  # nothing recorded
    truth = {
        3: VehicleTruth(t=1.0, sysid=3, position=(0, 0, 1), downwash_exposure_s=2.5, collisions=1)
    }
    report = build_report(sc, rec, wall_time_s=math.nan, truth=truth)
    back = json.loads(report_json(report))
    assert back["captured"] is False and back["capture_time_s"] is None
    assert back["wall_time_s"] is None and back["lower_bound_m"] is None
    assert back["min_separation_m"] is None and back["min_obstacle_clearance_m"] is None
    assert back["collisions"] == 1 and back["vehicles"][2]["collided"] is True
    assert back["vehicles"][2]["final_vertex_error_m"] is None
    # NaN and infinities anywhere become null
    text = report_json(
        {
            "a": float("nan"),
            "b": [float("inf"), np.float64(1.5)],
            "c": np.int64(3),
            "d": np.bool_(True),
        }
    )
    assert json.loads(text) == {"a": None, "b": [None, 1.5], "c": 3, "d": True}


def test_moving_target_report_tracks():
    sc = load_scenario(find_scenario("fig7"))
    report = build_report(sc, run("fig7", hunt_s=15.0), wall_time_s=1.0)
    assert report["captured"] and report["mean_tracking_error_m"] is not None
    assert report["mean_tracking_error_m"] < 0.3


def test_format_table():
    # the table of compare and demo: one line per comparison row; see tests/mission/test_compare.py
    from mission.analysis.compare import aggregate

    reports = [
        {"scenario": "fig4", "strategy": "pso", "captured": True, "capture_time_s": 3.2,
         "total_path_length_m": 20.0, "lower_bound_m": 17.44},
        {"scenario": "fig6", "strategy": "sliding_mode", "captured": False,
         "capture_time_s": None, "total_path_length_m": 70.0, "lower_bound_m": 24.14},
        {"scenario": "fig7", "strategy": "pso", "captured": True, "capture_time_s": 5.0,
         "total_path_length_m": 30.0, "lower_bound_m": None},
    ]
    lines = format_table(aggregate(reports)).splitlines()
    assert lines[0].split("  ")[0] == "scenario"
    assert len(lines) == 2 + 3
    assert len({len(line) for line in lines[:2]}) == 1  # fixed width
    cols = [c for c in lines[0].split("  ") if c]
    fig4 = dict(zip(cols, lines[2].split(), strict=True))
    assert fig4["length m"] == "20.000" and fig4["paper m"] == "26.300"
    assert fig4["bound m"] == "17.440" and fig4["length/bound"] == "1.147"
    fig6 = dict(zip(cols, lines[3].split(), strict=True))
    assert fig6["captured"] == "0" and fig6["capture s"] == "-" and fig6["paper m"] == "65.510"
    fig7 = dict(zip(cols, lines[4].split(), strict=True))
    assert fig7["bound m"] == "-" and fig7["length/bound"] == "-" and fig7["paper m"] == "-"


def test_plots_are_png_files(tmp_path):
    sc = load_scenario(find_scenario("moving_obstacles"))
    rec = run("moving_obstacles")
    report = build_report(sc, rec, wall_time_s=1.0)
    paths = plot_all(rec, sc, report, tmp_path / "plots")
    assert [p.name for p in paths] == ["trajectories_3d.png", "top_view.png", "vertex_error.png"]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == PNG_SIGNATURE, p
        assert len(data) > 10_000, p


def test_plots_without_a_capture_or_target(tmp_path):
    sc = load_scenario(find_scenario("octahedron6"))
    rec = Recording.from_scenario(sc)
    starts = np.array(sc.vehicles.starts)
    for k in range(50):
        rec.append(0.1 * k, "hunt", starts + [0.0, 0.0, 0.02 * k])
    report = build_report(sc, rec, wall_time_s=0.5)
    assert not report["captured"]
    for p in plot_all(rec, sc, report, tmp_path):
        assert p.read_bytes()[:8] == PNG_SIGNATURE
