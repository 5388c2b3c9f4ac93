"""Collision checks: vehicle sphere against cylinders, spheres, boxes and other vehicles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.constants import VEHICLE_RADIUS_M
from protocol.payloads import Obstacle
from vehicle_emulator.collision import (
    check_collisions,
    check_obstacles,
    check_vehicles,
    obstacle_distance,
)

R = VEHICLE_RADIUS_M
PILLAR = Obstacle.cylinder("pillar", 2.5, 2.5, radius=0.5, height=10.0)  # the paper's Fig. 6
BALL = Obstacle.sphere("ball", (0.0, 0.0, 5.0), 1.0)
CRATE = Obstacle.box("crate", (-5.0, 0.0, 1.0), (1.0, 2.0, 1.0))


def test_cylinder_distance():
    assert obstacle_distance((2.5, 2.5, 5.0), PILLAR) == pytest.approx(-0.5)  # on the axis
    assert obstacle_distance((4.0, 2.5, 5.0), PILLAR) == pytest.approx(1.0)  # beside
    assert obstacle_distance((2.5, 2.5, 11.0), PILLAR) == pytest.approx(1.0)  # above the top
    assert obstacle_distance((2.5, 2.5, 9.9), PILLAR) == pytest.approx(-0.1)  # just under the top
    # beyond the rim, diagonally above: distance to the edge circle
    assert obstacle_distance((3.0 + 0.3, 2.5, 10.4), PILLAR) == pytest.approx(0.5)


def test_sphere_and_box_distance():
    assert obstacle_distance((0.0, 0.0, 7.0), BALL) == pytest.approx(1.0)
    assert obstacle_distance((0.0, 0.0, 5.0), BALL) == pytest.approx(-1.0)
    assert obstacle_distance((-5.0, 3.0, 1.0), CRATE) == pytest.approx(1.0)  # face
    assert obstacle_distance((-3.0, 3.0, 1.0), CRATE) == pytest.approx(math.sqrt(2))  # edge
    assert obstacle_distance((-5.0, 0.0, 1.0), CRATE) == pytest.approx(-1.0)  # centre


def test_vehicle_hits_obstacle_within_its_radius():
    obstacles = [PILLAR, BALL, CRATE]
    assert check_obstacles((3.0 + R - 0.01, 2.5, 5.0), obstacles) != ()
    assert check_obstacles((3.0 + R + 0.01, 2.5, 5.0), obstacles) == ()
    (hit,) = check_obstacles((3.1, 2.5, 5.0), obstacles)
    assert hit.what == "obstacle" and hit.id == "pillar" and hit.label == "obstacle:pillar"
    assert hit.clearance_m == pytest.approx(0.1 - R)
    assert check_obstacles((2.5, 2.5, 10.0 + R + 0.01), obstacles) == ()  # flying over the top
    assert check_obstacles((0.0, 0.0, 6.0 + R - 0.01), obstacles)[0].id == "ball"
    assert check_obstacles((-5.0, 0.0, 2.2), obstacles, radius=0.3)[0].id == "crate"
    assert check_obstacles((0, 0, 0), []) == ()


def test_nearest_first_and_radius_parameter():
    near_both = (0.0, 0.0, 3.9)  # 0.1 below the ball
    box = Obstacle.box("under", (0.0, 0.0, 3.0), (1.0, 1.0, 0.6))  # top at 3.6, 0.3 below
    hits = check_obstacles(near_both, [box, BALL], radius=0.5)
    assert [h.id for h in hits] == ["ball", "under"]
    assert check_obstacles(near_both, [box, BALL], radius=0.05) == ()


def test_moving_obstacles_are_extrapolated_when_time_given():
    moving = Obstacle.sphere("m", (0.0, 0.0, 5.0), 1.0, velocity=(1.0, 0.0, 0.0), t=0.0)
    assert check_obstacles((3.0, 0.0, 5.0), [moving]) == ()
    assert check_obstacles((3.0, 0.0, 5.0), [moving], t=2.0)[0].id == "m"


def test_vehicles_touch_below_twice_the_radius():
    others = {2: (2 * R - 0.01, 0.0, 1.0), 3: (0.0, 2 * R + 0.01, 1.0), 4: (5.0, 5.0, 5.0)}
    hits = check_vehicles((0.0, 0.0, 1.0), others)
    assert [(h.what, h.id) for h in hits] == [("vehicle", "2")]
    assert hits[0].clearance_m == pytest.approx(-0.01)
    assert check_vehicles((0.0, 0.0, 1.0), list(others.items()), radius=0.3)[0].id == "2"
    # their own radius when known
    assert check_vehicles((0, 0, 1.0), {3: (0, 0.6, 1.0)}, other_radii={3: 0.4})[0].id == "3"
    assert check_vehicles((0, 0, 1.0), {}) == ()


def test_non_finite_inputs_hit_nothing():
    assert check_obstacles((math.nan, 0.0, 0.0), [PILLAR]) == ()
    assert check_vehicles((0, 0, 0), {2: (np.nan, 0, 0)}) == ()
    assert check_vehicles((np.inf, 0, 0), {2: (0, 0, 0)}) == ()


def test_check_collisions_combines_both():
    hits = check_collisions((3.1, 2.5, 5.0), [PILLAR], {7: (3.1, 2.5, 5.2)})
    assert {h.label for h in hits} == {"obstacle:pillar", "vehicle:7"}
    assert hits[0].clearance_m <= hits[1].clearance_m
