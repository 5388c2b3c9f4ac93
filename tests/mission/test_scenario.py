"""Scenario schema: every error with its exact one-line message, defaults, shipped files."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import pytest

from mission.scenario.schema import (
    SCENARIO_DIR,
    Scenario,
    ScenarioError,
    find_scenario,
    list_scenarios,
    load_scenario,
    sanitise_arena_name,
    scenario_from_dict,
)
from world_emulator.world import Bounds, CircleTarget, StaticTarget, WorldDescription

ROOT = Path(__file__).resolve().parents[2]
FIG5_STARTS = ((4.0, 4.0, 5.0), (4.0, -4.0, 3.0), (-4.0, 4.0, 3.0), (-4.0, -4.0, 4.0))
FIG_HOMES = ((4.0, 4.0), (4.0, -4.0), (-4.0, 4.0), (-4.0, -4.0))


def base() -> dict:
    """A valid scenario table: the Fig. 6 set-up."""
    return {
        "name": "base",
        "seed": 1,
        "speed_factor": 4.0,
        "time_limit_s": 60.0,
        "arena": {"bounds": {"lower": [-10, -10, 0], "upper": [10, 10, 15]}},
        "vehicles": {
            "count": 4,
            "homes": [[4, 4], [4, -4], [-4, 4], [-4, -4]],
            "starts": [[4, 4, 5], [4, -4, 3], [-4, 4, 3], [-4, -4, 4]],
        },
        "target": {"motion": "static", "position": [0, 0, 8]},
        "obstacles": [
            {"id": "pillar", "kind": "cylinder", "centre": [2.5, 2.5], "radius": 0.5, "height": 10}
        ],
        "formation": {"shape": "auto", "size": 1.0},
        "strategy": {"name": "pso", "params": {}},
        "control": {"mode": "position"},
        "limits": {"v_max": 5.0, "a_max": 5.0, "dt": 0.2},
        "capture": {"radius": 0.3, "hold_s": 1.0},
    }


def _set(path: str, value):
    """A mutation setting d[a][b][i] = value for path 'a.b[i]' (value DELETE removes it)."""

    def mutate(d: dict) -> None:
        parts: list = []
        for chunk in path.split("."):
            name, *idx = chunk.replace("]", "").split("[")
            parts.append(name)
            parts.extend(int(i) for i in idx)
        node = d
        for p in parts[:-1]:
            node = node[p]
        if value is DELETE:
            del node[parts[-1]]
        else:
            node[parts[-1]] = value

    return mutate


DELETE = object()

ERRORS = [
    # types
    ("vehicles.homes[2]", [-4, 4, 0], "vehicles.homes[2]: expected 2 numbers, got 3"),
    ("vehicles.homes[1]", 5, "vehicles.homes[1]: expected 2 numbers, got 5"),
    ("vehicles.homes[1]", [4, "a"], "vehicles.homes[1][1]: expected a number, got 'a'"),
    ("vehicles.homes", "abc", "vehicles.homes: expected a list of [x, y] points, got 'abc'"),
    ("vehicles.starts[0]", [4, 4], "vehicles.starts[0]: expected 3 numbers, got 2"),
    ("vehicles.starts[3]", [-4, -4, True], "vehicles.starts[3][2]: expected a number, got true"),
    ("speed_factor", True, "speed_factor: expected a number, got true"),
    ("speed_factor", "fast", "speed_factor: expected a number, got 'fast'"),
    ("time_limit_s", math.inf, "time_limit_s: must be finite, got inf"),
    ("time_limit_s", math.nan, "time_limit_s: must be finite, got nan"),
    ("seed", 1.5, "seed: expected an integer, got 1.5"),
    ("seed", True, "seed: expected an integer, got true"),
    ("vehicles.count", 4.0, "vehicles.count: expected an integer, got 4"),
    ("name", 3, "name: expected a string, got 3"),
    ("limits", 5, "limits: expected a table, got 5"),
    ("strategy.params", [1], "strategy.params: expected a table, got a list"),
    ("target.position", [0, True, 8], "target.position[1]: expected a number, got true"),
    ("obstacles[0].radius", True, "obstacles[0].radius: expected a number, got true"),
    ("obstacles[0].centre", [2.5, "x"], "obstacles[0].centre[1]: expected a number, got 'x'"),
    (
        "vehicles.params",
        {"COM_OBL_RC_ACT": "x"},
        "vehicles.params.COM_OBL_RC_ACT: expected a number, got 'x'",
    ),
    (
        "vehicles.params",
        {"COM_OBL_RC_ACT": False},
        "vehicles.params.COM_OBL_RC_ACT: expected a number, got false",
    ),
    (
        "vehicles.params",
        {"THIS_NAME_IS_TOO_LONG": 1},
        "vehicles.params.THIS_NAME_IS_TOO_LONG: not a PX4 parameter name "
        "(1 to 16 letters, digits or _)",
    ),
    # ranges
    ("capture.radius", -1, "capture.radius: must be > 0, got -1"),
    ("capture.radius", 0, "capture.radius: must be > 0, got 0"),
    ("capture.hold_s", -0.5, "capture.hold_s: must be >= 0, got -0.5"),
    ("speed_factor", 0, "speed_factor: must be > 0, got 0"),
    ("time_limit_s", -60, "time_limit_s: must be > 0, got -60"),
    ("limits.v_max", 0.0, "limits.v_max: must be > 0, got 0"),
    ("limits.a_max", -5, "limits.a_max: must be > 0, got -5"),
    ("limits.dt", 0, "limits.dt: must be > 0, got 0"),
    ("formation.size", -1, "formation.size: must be > 0, got -1"),
    ("seed", -1, "seed: must be >= 0, got -1"),
    ("vehicles.count", 0, "vehicles.count: must be >= 1, got 0"),
    # names and choices
    (
        "strategy.name",
        "foo",
        "strategy.name: unknown strategy 'foo' (choose pso, flocking, sliding_mode)",
    ),
    (
        "control.mode",
        "velocity",
        "control.mode: unknown mode 'velocity' (choose position, attitude)",
    ),
    (
        "formation.shape",
        "blob",
        "formation.shape: unknown shape 'blob' (choose auto, spread, tetrahedron, octahedron, "
        "cube, icosahedron, dodecahedron, cube_tilted, icosahedron_tilted, dodecahedron_tilted)",
    ),
    (
        "formation.shape",
        "cube",
        "formation.shape: 'cube' has 8 vertices but there are 4 vehicles (use auto or spread)",
    ),
    ("arena.name", "a/b", "arena.name: not a valid key chunk: arena 'a/b' must not contain /"),
    ("arena.name", "", "arena.name: not a valid key chunk: arena must not be empty"),
    # unknown keys anywhere
    ("limits.vmax", 5, "limits.vmax: unknown key"),
    ("speed", 1, "speed: unknown key"),
    ("vehicles.home", [], "vehicles.home: unknown key"),
    ("capture.radius_m", 1, "capture.radius_m: unknown key"),
    ("target.colour", "red", "target.colour: unknown key"),
    ("obstacles[0].colour", "red", "obstacles[0].colour: unknown key"),
    ("arena.bounds.middle", [0, 0, 0], "arena.bounds.middle: unknown key"),
    # missing
    ("target", DELETE, "target: missing"),
    ("vehicles", DELETE, "vehicles: missing"),
    ("vehicles.count", DELETE, "vehicles.count: missing"),
    ("vehicles.starts", DELETE, "vehicles.starts: missing"),
    ("target.position", DELETE, "target.position: missing"),
    ("obstacles[0].id", DELETE, "obstacles[0].id: missing"),
    # counts
    ("vehicles.homes", [[4, 4], [4, -4], [-4, 4]], "vehicles.count: 3 homes given for 4 vehicles"),
    ("vehicles.starts", [[4, 4, 5]] * 1, "vehicles.count: 1 starts given for 4 vehicles"),
    # geometry
    (
        "vehicles.homes[1]",
        [4, 4.3],
        "vehicles.homes[1]: 0.30 m from vehicles.homes[0], must be at least 0.5 m apart",
    ),
    (
        "vehicles.homes[3]",
        [4, -4],
        "vehicles.homes[3]: 0.00 m from vehicles.homes[1], must be at least 0.5 m apart",
    ),
    (
        "vehicles.starts[2]",
        [4, -4, 3.2],
        "vehicles.starts[2]: 0.20 m from vehicles.starts[1], must be at least 0.5 m apart",
    ),
    ("vehicles.homes[0]", [12, 4], "vehicles.homes[0]: [12, 4] is outside the arena bounds"),
    (
        "vehicles.starts[0]",
        [20, 4, 5],
        "vehicles.starts[0]: [20, 4, 5] is outside the arena bounds",
    ),
    (
        "vehicles.starts[0]",
        [4, 4, 16],
        "vehicles.starts[0]: [4, 4, 16] is outside the arena bounds",
    ),
    (
        "vehicles.starts[1]",
        [4, -4, 0],
        "vehicles.starts[1]: z must be > 0 (above the ground), got 0",
    ),
    (
        "vehicles.homes[0]",
        [2.5, 2.9],
        "vehicles.homes[0]: inside obstacle 'pillar' (closer than 0.25 m to its surface)",
    ),
    (
        "vehicles.starts[0]",
        [2.5, 3.2, 5],
        "vehicles.starts[0]: inside obstacle 'pillar' (closer than 0.25 m to its surface)",
    ),
    ("target.position", [0, 0, 20], "target.position: [0, 0, 20] is outside the arena bounds"),
    (
        "target",
        {"motion": "circle", "centre": [0, 0, 8], "radius": 10.5, "speed": 0.1},
        "target.radius: the circle (centre [0, 0, 8], radius 10.5) leaves the arena bounds",
    ),
    (
        "target",
        {"motion": "waypoints", "waypoints": [[0, 0, 5], [11, 0, 5]], "speed": 1},
        "target.waypoints[1]: [11, 0, 5] is outside the arena bounds",
    ),
    # world_emulator.world's errors, key prefixed
    (
        "target.motion",
        "spiral",
        "target.motion: expected one of static, circle, waypoints, evasive, got 'spiral'",
    ),
    (
        "target",
        {"motion": "circle", "centre": [0, 0, 8], "radius": -1, "speed": 0.1},
        "target.radius: must be > 0, got -1",
    ),
    (
        "target",
        {"motion": "evasive", "start": [0, 0, 20], "max_speed": 1},
        "target.start: (0.0, 0.0, 20.0) is outside the bounds",
    ),
    (
        "obstacles[0].kind",
        "cone",
        "obstacles[0].kind: expected one of cylinder, sphere, box, got 'cone'",
    ),
    ("obstacles[0].id", "a/b", "obstacles[0].id: 'a/b' must not contain /"),
    (
        "arena.bounds",
        {"lower": [0, 0, 0], "upper": [-1, 1, 1]},
        "arena.bounds: lower (0.0, 0.0, 0.0) must be below upper (-1.0, 1.0, 1.0)",
    ),
    (
        "arena.bounds",
        {"lower": [0, 0, 0], "upper": [1, 1]},
        "arena.bounds.upper: expected 3 numbers, got 2",
    ),
    ("obstacles", {"id": "x"}, "obstacles: expected a list of tables ([[obstacles]]), got a table"),
]


@pytest.mark.parametrize(
    ("path", "value", "message"), ERRORS, ids=[f"{p}={v!r}"[:60] for p, v, _ in ERRORS]
)
def test_schema_errors_have_exact_one_line_messages(path, value, message):
    d = base()
    _set(path, value)(d)
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d, "x.toml")
    assert str(info.value) == f"x.toml: {message}"
    assert "\n" not in str(info.value)
    assert info.value.source == "x.toml"
    assert f"{info.value.key}: {info.value.problem}" == message


def test_duplicate_obstacle_id():
    d = base()
    d["obstacles"].append(dict(d["obstacles"][0], centre=[-2.5, 2.5]))
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d, "x.toml")
    assert str(info.value) == "x.toml: obstacles[1].id: duplicate id 'pillar' (also obstacles[0])"


def test_file_name_from_the_example():
    d = base()
    d["vehicles"]["homes"][2] = [-4, 4, 0]
    with pytest.raises(
        ScenarioError,
        match=r"^fig5\.toml: vehicles\.homes\[2\]: expected 2 "
        r"numbers, got 3$",
    ):
        scenario_from_dict(d, "fig5.toml")


def test_toml_syntax_error_names_the_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("x.toml").write_text('name = "x"\nseed = 1\nspeed_factor = \n')
    with pytest.raises(ScenarioError) as info:
        load_scenario("x.toml")
    assert str(info.value) == "x.toml: line 3: Invalid value"
    Path("y.toml").write_text('name = "y"\nseed = [1, 2\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario("y.toml")
    assert str(info.value).startswith("y.toml: line ")
    assert "Unclosed array" in str(info.value)


def test_missing_and_unreadable_files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ScenarioError) as info:
        load_scenario("x.toml")
    assert str(info.value) == "x.toml: cannot read: No such file or directory"
    Path("bin.toml").write_bytes(b"name = '\xff'\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario("bin.toml")
    assert str(info.value) == "bin.toml: cannot read: not UTF-8 text"
    with pytest.raises(ScenarioError) as info:
        find_scenario("nope")
    assert str(info.value).startswith(
        "nope: cannot read: no such file, and no shipped scenario of that name (shipped: "
    )


def test_defaults_for_a_minimal_file(tmp_path):
    path = tmp_path / "my run.toml"
    path.write_text(
        "[vehicles]\ncount = 1\nhomes = [[0, 0]]\nstarts = [[0, 0, 2]]\n"
        "[target]\nposition = [3, 0, 2]\n"
    )
    s = load_scenario(path)
    assert s.name == "my run"
    assert s.arena.name == "my_run"
    assert s.description == ""
    assert (s.seed, s.speed_factor, s.time_limit_s) == (0, 1.0, 60.0)
    assert s.arena.bounds == Bounds()
    assert (s.formation.shape, s.formation.size) == ("auto", 1.0)
    assert (s.strategy.name, dict(s.strategy.params)) == ("pso", {})
    assert s.control.mode == "position"
    assert (s.limits.v_max, s.limits.a_max, s.limits.dt) == (5.0, 5.0, 0.2)
    assert (s.capture.radius, s.capture.hold_s) == (0.3, 1.0)
    assert s.obstacles == ()
    assert dict(s.vehicles.params) == {}
    assert s.sysids == (1,)
    assert isinstance(s.world_description().target, StaticTarget)
    assert s.source == str(path)


def test_sanitised_arena_names():
    assert sanitise_arena_name("fig5") == "fig5"
    assert sanitise_arena_name(" a/b*c $d ") == "a_b_c_d"
    assert sanitise_arena_name("///") == "arena"


def test_valid_scenario_values_and_world():
    d = base()
    d["vehicles"]["params"] = {"COM_OBL_RC_ACT": 4, "MPC_XY_VEL_MAX": 5.0}
    d["strategy"]["params"] = {"n_particles": 60, "avoidance": {"c1_xy": 1.0}}
    s = scenario_from_dict(d, "x.toml")
    assert isinstance(s, Scenario)
    assert s.vehicles.homes == FIG_HOMES
    assert s.vehicles.starts == FIG5_STARTS
    assert dict(s.vehicles.params) == {"COM_OBL_RC_ACT": 4, "MPC_XY_VEL_MAX": 5.0}
    assert s.strategy.params["avoidance"] == {"c1_xy": 1.0}
    world = s.world_description()
    assert isinstance(world, WorldDescription)
    assert world.bounds == Bounds((-10, -10, 0), (10, 10, 15))
    (pillar,) = world.obstacles
    assert (pillar.id, pillar.kind, pillar.centre, pillar.radius, pillar.height) == (
        "pillar",
        "cylinder",
        (2.5, 2.5, 0.0),
        0.5,
        10.0,
    )
    # the input is not aliased
    d["strategy"]["params"]["n_particles"] = 1
    assert s.strategy.params["n_particles"] == 60


def test_round_trip_and_overrides():
    s = scenario_from_dict(base(), "x.toml")
    again = scenario_from_dict(s.to_dict(), "x.toml")
    assert again == s
    o = s.with_overrides(strategy="sliding_mode", control="attitude", speed_factor=8, seed=7)
    assert (o.strategy.name, o.control.mode, o.speed_factor, o.seed) == (
        "sliding_mode",
        "attitude",
        8.0,
        7,
    )
    assert o.vehicles == s.vehicles and o.world is s.world
    assert s.strategy.name == "pso"  # the original is unchanged
    with pytest.raises(ScenarioError) as info:
        s.with_overrides(strategy="foo")
    assert str(info.value) == (
        "override: strategy.name: unknown strategy 'foo' (choose pso, flocking, sliding_mode)"
    )
    with pytest.raises(ScenarioError, match=r"^override: speed_factor: must be > 0, got -2$"):
        s.with_overrides(speed_factor=-2)
    with pytest.raises(ScenarioError, match=r"^override: seed: expected an integer"):
        s.with_overrides(seed=1.5)  # type: ignore[arg-type]


def test_six_hunters_need_a_six_vertex_shape():
    d = base()
    d["vehicles"] = {
        "count": 6,
        "homes": [[6, 0], [3, 5], [-3, 5], [-6, 0], [-3, -5], [3, -5]],
        "starts": [[6, 0, 4], [3, 5, 3], [-3, 5, 5], [-6, 0, 3], [-3, -5, 4], [3, -5, 2]],
    }
    for shape in ("auto", "octahedron", "spread"):
        d["formation"]["shape"] = shape
        assert scenario_from_dict(d, "x.toml").formation.shape == shape
    d["formation"]["shape"] = "tetrahedron"
    with pytest.raises(ScenarioError, match="'tetrahedron' has 4 vertices but there are 6"):
        scenario_from_dict(d, "x.toml")


# ---------------------------------------------------------------------------------------------
# shipped scenarios

SHIPPED = ("evasive", "fig4", "fig5", "fig6", "fig7", "moving_obstacles", "octahedron6")


def test_list_and_find_shipped_scenarios():
    assert set(SHIPPED) <= set(list_scenarios())
    assert find_scenario("fig5") == SCENARIO_DIR / "fig5.toml"
    assert find_scenario("fig5.toml") == SCENARIO_DIR / "fig5.toml"
    path = SCENARIO_DIR / "fig6.toml"
    assert find_scenario(str(path)) == path


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_loads(name):
    path = find_scenario(name)
    s = load_scenario(path)
    assert s.name == name and s.arena.name == name
    assert path.read_text().startswith("#"), "a comment header says what it reproduces"
    assert s.speed_factor > 0 and 40.0 <= s.time_limit_s <= 90.0
    assert (s.limits.v_max, s.limits.a_max, s.limits.dt) == (5.0, 5.0, 0.2)
    assert s.formation.size == 1.0
    # homes directly below the starts
    assert all(h == st[:2] for h, st in zip(s.vehicles.homes, s.vehicles.starts, strict=True))


@pytest.mark.parametrize(
    ("name", "starts", "target", "obstacles"),
    [
        ("fig4", ((4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 5)), (0, 0, 3), 0),
        ("fig5", FIG5_STARTS, (0, 0, 8), 0),
        ("fig6", FIG5_STARTS, (0, 0, 8), 1),
    ],
)
def test_paper_figures_static(name, starts, target, obstacles):
    s = load_scenario(find_scenario(name))
    assert s.vehicles.count == 4
    assert s.vehicles.starts == tuple(tuple(float(v) for v in p) for p in starts)
    assert s.vehicles.homes == tuple((float(p[0]), float(p[1])) for p in starts)
    assert s.formation.shape in ("auto", "tetrahedron")
    assert s.formation.vertices([0, 0, 0], 4).shape == (4, 3)
    world = s.world_description()
    assert world.target == StaticTarget(target)
    assert len(world.obstacles) == obstacles
    assert not s.target_moves


def test_paper_figure6_cylinder():
    (c,) = load_scenario(find_scenario("fig6")).world_description().obstacles
    assert (c.kind, c.centre, c.radius, c.height, c.is_moving) == (
        "cylinder",
        (2.5, 2.5, 0.0),
        0.5,
        10.0,
        False,
    )


def test_paper_figure7_circle():
    s = load_scenario(find_scenario("fig7"))
    assert s.vehicles.starts == FIG5_STARTS
    target = s.world_description().target
    assert isinstance(target, CircleTarget)
    assert (target.centre, target.radius, target.speed) == ((0.0, 0.0, 8.0), 4.0, 0.1)
    assert s.world_description().obstacles == ()
    assert s.target_moves
    assert s.time_limit_s >= 60.0


def test_beyond_the_paper_scenarios():
    octa = load_scenario(find_scenario("octahedron6"))
    assert octa.vehicles.count == 6 and octa.formation.shape == "octahedron"
    assert [o.kind for o in octa.world.obstacles] == ["cylinder"] * 3
    ev = load_scenario(find_scenario("evasive"))
    assert ev.vehicles.count == 4 and ev.target["motion"] == "evasive"
    mo = load_scenario(find_scenario("moving_obstacles"))
    assert any(o.is_moving for o in mo.world.obstacles)


def test_pyproject_ships_the_scenarios():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert data["tool"]["setuptools"]["package-data"]["mission"] == ["scenario/shipped/*.toml"]


def test_scenario_error_is_one_line_even_for_odd_input():
    d = copy.deepcopy(base())
    d["name"] = "a"
    d["arena"]["name"] = "line\nbreak"
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d, "x.toml")
    assert "\n" not in str(info.value)
    assert str(info.value).startswith("x.toml: arena.name: ")


# ---------------------------------------------------------------------------------------------
# strategy params, limits.dt, unions, booleans


def test_pso_params_are_applied():
    from mission.strategies import make_strategy

    d = base()
    d["strategy"]["params"] = {"n_particles": 12, "max_iter": 40, "lock_radius": 0.2,
                               "avoidance": {"c1_xy": 1.0}, "guard": {"gain": 1}}
    d["limits"]["dt"] = 0.1
    strategy = make_strategy(scenario_from_dict(d, "x.toml"))
    cfg = strategy.config
    assert (cfg.pso.n_particles, cfg.pso.max_iter, cfg.lock_radius) == (12, 40, 0.2)
    assert cfg.avoidance.c1_xy == 1.0 and cfg.guard.gain == 1.0
    assert cfg.pso.n_waypoints == 3  # the rest keeps its default
    assert cfg.replan_interval == 0.1  # limits.dt is the planning step
    assert cfg.limits.v_max == 5.0 and cfg.arena == ((-10, -10, 0), (10, 10, 15))


PARAM_ERRORS = [
    ("pso", {"n_particles": -5, "bogus_key": 1},
     "strategy.params.n_particles: must be >= 2, got -5"),
    ("pso", {"bogus_key": 1}, "strategy.params.bogus_key: unknown pso parameter (known: "),
    ("pso", {"n_particles": 10.5}, "strategy.params.n_particles: expected an integer, got 10.5"),
    ("pso", {"beta": True}, "strategy.params.beta: expected a number, got true"),
    ("pso", {"avoidance": {"nope": 1}}, "strategy.params.avoidance.nope: unknown key"),
    ("pso", {"avoidance": {"r_bet": 2}}, "strategy.params.avoidance: r_bet and h_bet must lie in"),
    ("pso", {"formation": {"size": 2}}, "strategy.params.formation: unknown pso parameter"),
    ("pso", {"assignment_cost": "far"}, "strategy.params.assignment_cost: expected one of"),
    ("flocking", {"c1": 1.0, "bogus": 1}, "strategy.params.bogus: unknown flocking parameter"),
    ("sliding_mode", {"phi": -1}, "strategy.params: lam, phi, d0, accel_tau, leash and "),
]


@pytest.mark.parametrize(("name", "params", "message"), PARAM_ERRORS)
def test_strategy_params_are_checked_when_the_scenario_loads(name, params, message):
    d = base()
    d["strategy"] = {"name": name, "params": params}
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d, "x.toml")
    assert str(info.value).startswith(f"x.toml: {message}")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("limits.dt", True, "limits.dt: expected a number, got true"),
        ("limits.dt", -0.2, "limits.dt: must be > 0, got -0.2"),
        ("capture.hold_s", False, "capture.hold_s: expected a number, got false"),
        ("vehicles.count", True, "vehicles.count: expected an integer, got true"),
        ("target.motion", 7, "target.motion: expected one of static, circle, waypoints, "
         "evasive, got 7"),
        ("target", {"motion": "circle", "centre": [0, 0, 8], "radius": 2, "speed": True},
         "target.speed: expected a number, got true"),
        ("obstacles[1]", {"id": "b", "kind": "cone", "centre": [0, 5, 4]},
         "obstacles[1].kind: expected one of cylinder, sphere, box, got 'cone'"),
        ("obstacles[1]", {"id": "b", "centre": [0, 5, 4]}, "obstacles[1].kind: missing"),
        ("obstacles[1]", {"id": "b", "kind": "sphere", "centre": [0, 5, 4], "radius": 1,
                          "height": 2}, "obstacles[1].height: unknown key"),
    ],
)
def test_unions_and_booleans_name_the_key(path, value, message):
    d = base()
    d["obstacles"].append({"id": "ball", "kind": "sphere", "centre": [-5, 0, 4], "radius": 0.5})
    _set(path, value)(d)
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d, "x.toml")
    assert str(info.value) == f"x.toml: {message}"


def test_with_overrides_keeps_params_only_for_their_strategy():
    d = base()
    d["strategy"]["params"] = {"n_particles": 12}
    s = scenario_from_dict(d, "x.toml")
    assert dict(s.with_overrides(strategy="pso").strategy.params) == {"n_particles": 12}
    assert dict(s.with_overrides(strategy="flocking").strategy.params) == {}


def test_cli_exits_2_with_one_line_naming_the_key(tmp_path, capsys):
    from mission import cli

    text = (ROOT / "mission/scenario/shipped/fig4.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('[strategy]\n', '[strategy]\nparams = { n_particles = -5, '
                                'bogus_key = 1 }\n', 1) if "[strategy]\n" in text
                   else text + '\n[strategy]\nparams = { n_particles = -5, bogus_key = 1 }\n')
    assert cli.main(["run", str(bad), "--inprocess"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"uav-hunt: error: {bad}: strategy.params.n_particles: must be >= 2, got -5"]
