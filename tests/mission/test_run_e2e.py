"""Whole hunts: `uav-hunt run` with real processes (SITL), in-process and external modes.

Each SITL run starts a zenoh router, the world and one vehicle process per hunter, flies
take-off, approach, hunt and landing through the GCS (Fleet over MAVLink, Picture over
zenoh) and tears everything down.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from mission.analysis.report import PAPER_TOTAL_LENGTH_M
from mission.scenario import find_scenario, load_scenario
from tests.conftest import ROOT

pytestmark = pytest.mark.timeout(240)


def uav_hunt(*args: str, timeout: float = 200) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mission", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=dict(os.environ),
    )


def run_json(*args: str) -> dict:
    r = uav_hunt("run", *args, "--json", "--no-plots")
    assert r.returncode in (0, 1), r.stderr
    return json.loads(r.stdout)


def assert_hunted(report: dict, scenario_limit_s: float) -> None:
    assert report["captured"], report
    assert report["capture_time_s"] < scenario_limit_s
    assert report["collisions"] == 0
    for v in report["vehicles"]:
        assert v["final_vertex_error_m"] < 0.3, v
        assert not v["collided"]


def _count(tlog, msg_type: str) -> int:
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tlog), dialect="common")
    n = 0
    while log.recv_match(type=msg_type) is not None:
        n += 1
    log.close()
    return n


def test_sitl_fig5_position_control_writes_everything(tmp_path):
    r = uav_hunt("run", "fig5", "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert_hunted(report, 40.0)
    assert report["mode"] == "sitl" and report["control"] == "position"
    assert report["total_path_length_m"] < PAPER_TOTAL_LENGTH_M[("fig5", "pso")]
    assert report["total_path_length_m"] >= report["lower_bound_m"]
    assert report["lower_bound_m"] == pytest.approx(24.05, abs=0.2)
    on_disk = json.loads((tmp_path / "report.json").read_text())
    assert on_disk["total_path_length_m"] == report["total_path_length_m"]
    header = (tmp_path / "trajectories.csv").read_text().splitlines()[0]
    assert header.startswith("time,vehicle,x,y,z,vx,vy,vz,vertex_x")
    tlogs = sorted((tmp_path / "tlogs").glob("*.tlog"))
    assert len(tlogs) == 4 and all(t.stat().st_size > 10_000 for t in tlogs)
    # the GCS asked the vehicles to stop PX4's 50 Hz HIGHRES_IMU (it reads no IMU): only
    # what came before its SET_MESSAGE_INTERVAL, not 50 a second of the whole flight
    imu = _count(tlogs[0], "HIGHRES_IMU")
    assert imu < 50 < _count(tlogs[0], "LOCAL_POSITION_NED")
    for png in ("trajectories_3d.png", "top_view.png", "vertex_error.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sitl_fig5_attitude_control(tmp_path):
    report = run_json("fig5", "--control", "attitude", "--speed", "2", "--out", str(tmp_path))
    assert_hunted(report, 40.0)
    assert report["control"] == "attitude"


@pytest.mark.parametrize("figure", ["fig4", "fig5", "fig6"])
def test_inprocess_static_figures_beat_the_paper(tmp_path, figure):
    report = run_json(figure, "--inprocess", "--out", str(tmp_path))
    assert_hunted(report, 40.0)
    assert report["total_path_length_m"] < PAPER_TOTAL_LENGTH_M[(figure, "pso")]
    assert report["min_obstacle_clearance_m"] is None or report["min_obstacle_clearance_m"] > 0.25


def test_inprocess_fig7_tracks_the_moving_target(tmp_path):
    report = run_json("fig7", "--inprocess", "--out", str(tmp_path))
    assert report["captured"] and report["collisions"] == 0
    assert report["mean_tracking_error_m"] < 0.5


def test_inprocess_is_deterministic(tmp_path):
    a = run_json("fig6", "--inprocess", "--out", str(tmp_path / "a"))
    b = run_json("fig6", "--inprocess", "--out", str(tmp_path / "b"))
    assert a["total_path_length_m"] == b["total_path_length_m"]
    assert a["capture_time_s"] == b["capture_time_s"]


def test_external_and_inprocess_agree_with_sitl(tmp_path, processes):
    # Fig. 5; bench/bench_modes.py compares all four figures (SITL varies run to run: a
    # hunter's post-arrival overshoot near the 0.3 m capture radius can delay capture).
    sitl = run_json("fig5", "--out", str(tmp_path / "sitl"))
    inproc = run_json("fig5", "--inprocess", "--out", str(tmp_path / "inprocess"))
    scenario = load_scenario(find_scenario("fig5"))
    for i, home in enumerate(scenario.vehicles.homes):
        processes.vehicle(i, 4.0, home)
    external = run_json("fig5", "--external", "--out", str(tmp_path / "external"))
    for r in (sitl, inproc, external):
        assert r["captured"], r
    ref = sitl["total_path_length_m"]
    assert inproc["total_path_length_m"] == pytest.approx(ref, rel=0.05)
    assert external["total_path_length_m"] == pytest.approx(ref, rel=0.05)
    assert external["mode"] == "external"


def test_bad_scenario_is_exit_2_naming_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    src = (ROOT / "mission" / "scenario" / "shipped" / "fig5.toml").read_text()
    bad.write_text(src.replace("radius = 0.3", "radius = -1"))
    r = uav_hunt("run", str(bad))
    assert r.returncode == 2
    assert r.stderr.strip() == f"uav-hunt: error: {bad}: capture.radius: must be > 0, got -1"


def test_unknown_scenario_is_exit_2(tmp_path):
    r = uav_hunt("run", "no-such-figure")
    assert r.returncode == 2
    assert "no-such-figure" in r.stderr and "Traceback" not in r.stderr


def test_demo_inprocess_prints_the_comparison_table(tmp_path):
    r = uav_hunt("demo", "--inprocess", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    header = lines[0].split()
    assert header[:4] == ["scenario", "strategy", "runs", "captured"]
    rows = {tuple(line.split()[:2]): line.split() for line in lines[2:9]}
    for key, paper in (
        (("fig4", "pso"), "26.300"),
        (("fig5", "pso"), "36.070"),
        (("fig6", "pso"), "53.940"),
        (("fig4", "flocking"), "36.000"),
        (("fig5", "sliding_mode"), "57.020"),
        (("fig6", "sliding_mode"), "65.510"),
    ):
        cells = rows[key]
        assert cells[2:4] == ["1", "1"], cells  # one run, captured
        assert cells[-1] == paper, cells
    for fig in ("fig4", "fig5", "fig6", "fig7", "fig6-sliding_mode"):
        assert (tmp_path / fig / "report.json").is_file()
        assert (tmp_path / fig / "trajectories_3d.png").is_file()
