"""Bad input is an error of the file, named by its key, before any process starts: a
target inside an obstacle, more hunters than PX4 SITL's port plan holds, vehicle
parameters the emulator would refuse, a speed factor no process accepts."""

from __future__ import annotations

import math

import pytest

from mission import cli
from mission.scenario import ScenarioError, scenario_from_dict
from tests.mission.test_scenario import base


def _error(mutate) -> str:
    d = base()
    mutate(d)
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d, "bad.toml")
    return str(info.value)


def test_a_static_target_inside_an_obstacle():
    def inside(d):
        d["target"]["position"] = [2.5, 2.7, 8]

    assert _error(inside) == "bad.toml: target.position: it is inside obstacle 'pillar'"


def test_a_circling_target_whose_circle_crosses_an_obstacle():
    def circle(d):
        d["target"] = {"motion": "circle", "centre": [0, 0, 8], "radius": 3.5355, "speed": 0.1}

    assert _error(circle) == "bad.toml: target.centre: the circle passes inside obstacle 'pillar'"


def test_a_waypoint_inside_an_obstacle_is_named_by_index():
    def waypoints(d):
        d["target"] = {"motion": "waypoints", "waypoints": [[0, 0, 8], [2.5, 2.5, 5]], "speed": 1}

    assert _error(waypoints) == "bad.toml: target.waypoints[1]: it is inside obstacle 'pillar'"


def test_more_hunters_than_the_port_plan_holds():
    def many(d):
        n = 41
        d["vehicles"] = {
            "count": n,
            "homes": [[-9.5 + 0.5 * (i % 39), -9.5 + 3 * (i // 39)] for i in range(n)],
            "starts": [[-9.5 + 0.5 * (i % 39), -9.5 + 3 * (i // 39), 2] for i in range(n)],
        }
        d["obstacles"] = []
        d["formation"]["shape"] = "spread"

    message = _error(many)
    assert message.startswith("bad.toml: vehicles.count: at most 40 on PX4 SITL's port plan")
    assert message.endswith("got 41")


@pytest.mark.parametrize(
    "params, key, problem",
    [
        ({"MPC_XY_P": math.nan}, "MPC_XY_P", "must be finite, got nan"),
        ({"MPC_XY_P": 1000.0}, "MPC_XY_P", "1000 outside [0, 2]"),
        ({"NOT_A_PARAM": 1.0}, "NOT_A_PARAM", "unknown parameter 'NOT_A_PARAM'"),
    ],
)
def test_vehicle_parameters_the_emulator_would_refuse(params, key, problem):
    def bad(d):
        d["vehicles"]["params"] = params

    assert _error(bad) == f"bad.toml: vehicles.params.{key}: {problem}"


@pytest.mark.parametrize("k", [0.01, 101.0, 500.0])
def test_a_speed_factor_outside_the_range_every_process_accepts(k):
    def fast(d):
        d["speed_factor"] = k

    assert _error(fast) == f"bad.toml: speed_factor: must be in 0.05..100, got {k:g}"


def test_the_command_line_says_it_in_one_line_with_exit_2(tmp_path, capsys):
    src = tmp_path / "bad.toml"
    src.write_text(
        'name = "bad"\n[vehicles]\ncount = 1\nhomes = [[0, 0]]\nstarts = [[0, 0, 2]]\n'
        '[target]\nposition = [1, 1, 3]\n[[obstacles]]\nid = "box"\nkind = "box"\n'
        "centre = [1, 1, 3]\nhalf_extents = [0.5, 0.5, 0.5]\n"
    )
    assert cli.main(["run", str(src), "--inprocess", "--no-plots"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"uav-hunt: error: {src}: target.position: it is inside obstacle 'box'"]
