"""Target and obstacle motion of the simulated world, and the world description."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.payloads import Obstacle
from world_emulator.world import (
    Bounds,
    CircleTarget,
    EvasiveTarget,
    StaticTarget,
    TargetState,
    WaypointLoopTarget,
    WorldDescription,
    WorldError,
    obstacle_at,
)

DT = 0.05


def test_static_target_stays():
    m = StaticTarget((0.0, 0.0, 3.0))
    s = m.advance(m.start(), 10.0, np.array([[0.0, 0.0, 3.5]]))
    assert s == TargetState(10.0, (0.0, 0.0, 3.0), (0.0, 0.0, 0.0))


def test_circle_positions_are_exact():
    # the paper's Fig. 7: centre (0, 0, 8), radius 4, 0.1 m/s
    m = CircleTarget((0.0, 0.0, 8.0), 4.0, 0.1)
    assert m.start().position == (4.0, 0.0, 8.0)
    assert m.start().velocity == pytest.approx((0.0, 0.1, 0.0))
    quarter = 2 * math.pi * 4.0 / 4 / 0.1  # seconds for a quarter turn
    s = m.state_at(quarter)
    assert s.position == pytest.approx((0.0, 4.0, 8.0), abs=1e-12)
    assert s.velocity == pytest.approx((-0.1, 0.0, 0.0), abs=1e-12)
    for t in np.linspace(0, 1000, 101):
        s = m.state_at(float(t))
        angle = 0.1 / 4.0 * t
        assert s.position == pytest.approx((4 * math.cos(angle), 4 * math.sin(angle), 8.0))
        assert math.hypot(*s.position[:2]) == pytest.approx(4.0, abs=1e-12)
        assert math.hypot(*s.velocity) == pytest.approx(0.1, abs=1e-12)
        # velocity tangent to the circle
        assert s.position[0] * s.velocity[0] + s.position[1] * s.velocity[1] == pytest.approx(
            0.0, abs=1e-12
        )


def test_circle_phase_direction_and_stepping():
    m = CircleTarget((1.0, 2.0, 3.0), 2.0, 1.0, phase=math.pi / 2, direction=-1)
    assert m.start().position == pytest.approx((1.0, 4.0, 3.0))
    assert m.start().velocity == pytest.approx((1.0, 0.0, 0.0))  # clockwise from the top
    state = m.start()
    for k in range(1, 101):
        state = m.advance(state, k * DT)
    assert state == m.state_at(100 * DT)


def test_waypoint_loop():
    square = ((0.0, 0.0, 2.0), (4.0, 0.0, 2.0), (4.0, 4.0, 2.0), (0.0, 4.0, 2.0))
    m = WaypointLoopTarget(square, speed=2.0)
    assert m.loop_length == pytest.approx(16.0)
    assert m.state_at(0.0).position == (0.0, 0.0, 2.0)
    assert m.state_at(1.0).position == pytest.approx((2.0, 0.0, 2.0))
    assert m.state_at(1.0).velocity == pytest.approx((2.0, 0.0, 0.0))
    assert m.state_at(3.0).position == pytest.approx((4.0, 2.0, 2.0))
    assert m.state_at(7.0).velocity == pytest.approx((0.0, -2.0, 0.0))  # last leg, back home
    assert m.state_at(8.0 + 1.0).position == pytest.approx((2.0, 0.0, 2.0))  # loops
    single = WaypointLoopTarget(((1.0, 1.0, 1.0),), speed=1.0)
    assert single.state_at(5.0).position == (1.0, 1.0, 1.0)
    dup = WaypointLoopTarget(((0, 0, 0), (0, 0, 0), (2, 0, 0)), speed=1.0)
    assert dup.state_at(1.0).position == pytest.approx((1.0, 0.0, 0.0))


BOUNDS = Bounds((-10.0, -10.0, 0.5), (10.0, 10.0, 12.0))


def _run_evasive(m: EvasiveTarget, hunters, seconds: float) -> list[TargetState]:
    state = m.start()
    states = [state]
    for k in range(1, round(seconds / DT) + 1):
        state = m.advance(state, k * DT, hunters)
        states.append(state)
    return states


def test_evasive_moves_away_from_the_nearest_hunter_at_max_speed():
    m = EvasiveTarget((0.0, 0.0, 5.0), max_speed=2.0, bounds=BOUNDS)
    hunters = np.array([[-1.0, 0.0, 5.0], [8.0, 8.0, 5.0]])
    states = _run_evasive(m, hunters, 1.0)
    s = states[-1]
    assert s.position == pytest.approx((2.0, 0.0, 5.0))
    assert s.velocity == pytest.approx((2.0, 0.0, 0.0))
    distances = [np.linalg.norm(np.subtract(s.position, hunters[0])) for s in states]
    assert all(b > a for a, b in zip(distances, distances[1:], strict=False))


def test_evasive_stays_in_bounds_and_slides_along_walls():
    m = EvasiveTarget((8.0, 0.0, 5.0), max_speed=3.0, bounds=BOUNDS)
    hunter = np.array([[7.0, -0.5, 5.0]])  # pushes it east (into the wall) and a bit north
    states = _run_evasive(m, hunter, 4.0)
    for s in states:
        assert BOUNDS.contains(s.position)
        assert np.linalg.norm(s.velocity) <= 3.0 + 1e-9
    last = states[-1]
    assert last.position[0] == pytest.approx(10.0)
    assert last.position[1] > 5.0  # slid north along the east wall
    # cornered: it stops inside the corner, never leaves
    cornered = _run_evasive(
        EvasiveTarget((9.0, 9.0, 5.0), 3.0, BOUNDS, planar=True), np.array([[8.0, 8.0, 5.0]]), 2.0
    )
    assert cornered[-1].position == pytest.approx((10.0, 10.0, 5.0))
    assert all(BOUNDS.contains(s.position) for s in cornered)


def test_evasive_options():
    far = np.array([[-9.0, 0.0, 5.0]])
    calm = EvasiveTarget((0.0, 0.0, 5.0), 2.0, BOUNDS, alert_radius=5.0)
    assert _run_evasive(calm, far, 1.0)[-1].position == (0.0, 0.0, 5.0)
    assert _run_evasive(calm, None, 1.0)[-1].position == (0.0, 0.0, 5.0)
    planar = EvasiveTarget((0.0, 0.0, 5.0), 2.0, BOUNDS, planar=True)
    s = _run_evasive(planar, np.array([[-1.0, 0.0, 4.0]]), 1.0)[-1]
    assert s.position[2] == 5.0 and s.position[0] == pytest.approx(2.0)
    slow = EvasiveTarget((0.0, 0.0, 5.0), 2.0, BOUNDS, max_accel=1.0)
    first = _run_evasive(slow, np.array([[-1.0, 0.0, 5.0]]), DT)[-1]
    assert np.linalg.norm(first.velocity) == pytest.approx(1.0 * DT)
    # a hunter right on it: flees towards the arena centre, no NaN
    on_top = EvasiveTarget((5.0, 0.0, 6.25), 2.0, BOUNDS)
    s = _run_evasive(on_top, np.array([[5.0, 0.0, 6.25], [np.nan, 0, 0]]), DT)[-1]
    assert all(math.isfinite(v) for v in s.position + s.velocity)
    assert s.velocity[0] < 0


def test_moving_obstacle_bounces_inside_bounds():
    bounds = Bounds((0.0, 0.0, 0.0), (10.0, 10.0, 10.0))
    ball = Obstacle.sphere("ball", (5.0, 5.0, 5.0), 1.0, velocity=(2.0, 0.0, 0.0))
    # free flight, then the wall at x = 9 (centre) after 2 s, back by 1 m at 2.5 s
    assert obstacle_at(ball, 1.0, bounds).centre == pytest.approx((7.0, 5.0, 5.0))
    hit = obstacle_at(ball, 2.5, bounds)
    assert hit.centre == pytest.approx((8.0, 5.0, 5.0))
    assert hit.velocity == pytest.approx((-2.0, 0.0, 0.0))
    assert hit.t == 2.5
    # the other wall (x = 1) at 2 + 4 = 6 s, then forward again; period 8 s
    assert obstacle_at(ball, 7.0, bounds).centre == pytest.approx((3.0, 5.0, 5.0))
    assert obstacle_at(ball, 7.0, bounds).velocity == pytest.approx((2.0, 0.0, 0.0))
    assert obstacle_at(ball, 1.0 + 8.0 * 100, bounds).centre == pytest.approx((7.0, 5.0, 5.0))
    for t in np.linspace(0, 50, 501):
        c = obstacle_at(ball, float(t), bounds).centre
        assert 1.0 - 1e-9 <= c[0] <= 9.0 + 1e-9


def test_moving_cylinder_keeps_base_and_static_obstacles_stay():
    bounds = Bounds((-5.0, -5.0, 0.0), (5.0, 5.0, 10.0))
    post = Obstacle.cylinder("post", 0.0, 0.0, radius=0.5, height=4.0, velocity=(0.0, 1.0, 0.0))
    moved = obstacle_at(post, 5.0, bounds)  # wall at y = 4.5 after 4.5 s, back 0.5
    assert moved.centre == pytest.approx((0.0, 4.0, 0.0))
    still = Obstacle.box("b", (1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    assert obstacle_at(still, 3.0, bounds).centre == still.centre


WORLD = {
    "bounds": {"lower": [-10, -10, 0], "upper": [10, 10, 12]},
    "target": {"id": "0", "motion": "circle", "centre": [0, 0, 8], "radius": 4, "speed": 0.1},
    "obstacles": [
        {"id": "pillar", "kind": "cylinder", "centre": [2.5, 2.5], "radius": 0.5, "height": 10},
        {"id": "ball", "kind": "sphere", "centre": [0, 5, 4], "radius": 1, "velocity": [0.5, 0, 0]},
        {"id": "crate", "kind": "box", "centre": [-3, 0, 1], "half_extents": [1, 1, 1]},
    ],
}


def test_world_description_from_dict():
    w = WorldDescription.from_dict(WORLD)
    assert isinstance(w.target, CircleTarget) and w.target.radius == 4
    assert [o.id for o in w.obstacles] == ["pillar", "ball", "crate"]
    assert w.obstacles[0].centre == (2.5, 2.5, 0.0)
    assert w.obstacles_at(2.0)[1].centre == pytest.approx((1.0, 5.0, 4.0))
    evasive = WorldDescription.from_dict(
        {"target": {"motion": "evasive", "start": [0, 0, 5], "max_speed": 3, "planar": True}}
    )
    assert isinstance(evasive.target, EvasiveTarget) and evasive.target.bounds == Bounds()
    loop = WorldDescription.from_dict(
        {"target": {"motion": "waypoints", "waypoints": [[0, 0, 1], [1, 0, 1]], "speed": 1}}
    )
    assert isinstance(loop.target, WaypointLoopTarget)


def _with(path: str, value):
    import copy

    d = copy.deepcopy(WORLD)
    node = d
    parts = path.split(".")
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    last = parts[-1]
    if value is KeyError:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return d


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("target.radius", -4, "target.radius"),
        ("target.radius", KeyError, "target.radius: missing"),
        ("target.motion", "teleport", "target.motion"),
        ("target.colour", "red", "unknown key"),
        ("target.direction", 2, "target.direction"),
        ("target", KeyError, "target: missing"),
        ("obstacles.0.radius", 0, "obstacles[0].radius"),
        ("obstacles.1.kind", "cone", "obstacles[1].kind"),
        ("obstacles.2.half_extents", [1, 1], "obstacles[2].half_extents"),
        ("obstacles.2.id", "pillar", "duplicate"),
        ("obstacles.1.centre", [9.5, 5, 4], "must start inside the bounds"),
        ("bounds.lower", [0, 0, 20], "bounds"),
        ("extra", 1, "unknown key"),
    ],
)
def test_world_description_errors_name_the_key(path, value, message):
    with pytest.raises(WorldError, match=message.replace("[", r"\[").replace("]", r"\]")):
        WorldDescription.from_dict(_with(path, value))


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("target.radius", True, "target.radius: expected a number, got true"),
        ("target.centre", [0, 0, "8"], "target.centre[2]: expected a number, got '8'"),
        ("target.motion", 3, "target.motion: expected one of static, circle, waypoints, "
         "evasive, got 3"),
        ("obstacles.1.kind", "cone", "obstacles[1].kind: expected one of cylinder, sphere, box, "
         "got 'cone'"),
        ("obstacles.1.kind", KeyError, "obstacles[1].kind: missing"),
        ("obstacles.2.half_extents", [1, 0, 1], "obstacles[2].half_extents[1]: must be > 0, got 0"),
        ("obstacles.0.velocity", [0, 0], "obstacles[0].velocity: expected 3 numbers, got 2"),
        ("obstacles.0.height", math.inf, "obstacles[0].height: must be finite, got inf"),
        ("obstacles.2.id", "pillar", "obstacles[2].id: duplicate id 'pillar' (also obstacles[0])"),
        ("bounds.upper", KeyError, "bounds.upper: missing"),
        ("obstacles", {"id": "x"}, "obstacles: expected a list, got a table"),
    ],
)
def test_world_description_errors_are_exact(path, value, message):
    with pytest.raises(WorldError) as info:
        WorldDescription.from_dict(_with(path, value))
    assert str(info.value) == message
    assert f"{info.value.key}: {info.value.problem}" == message


def test_world_schema_accepts_what_the_models_take():
    w = WorldDescription.from_dict(
        {"target": {"motion": "evasive", "start": [0, 0, 5], "max_speed": 3, "alert_radius": 4,
                    "max_accel": 2, "id": 7},
         "obstacles": [{"id": 1, "kind": "cylinder", "centre": [0, 0, 2], "radius": 1,
                        "height": 1}]}
    )
    assert w.target_id == "7" and w.obstacles[0].id == "1"
    assert w.obstacles[0].centre == (0.0, 0.0, 2.0)
    assert isinstance(w.target, EvasiveTarget)
    assert (w.target.alert_radius, w.target.max_accel, w.target.planar) == (4.0, 2.0, False)
    with pytest.raises(WorldError, match=r"^target\.planar: expected true or false, got 1$"):
        WorldDescription.from_dict(
            {"target": {"motion": "evasive", "start": [0, 0, 5], "max_speed": 3, "planar": 1}}
        )
