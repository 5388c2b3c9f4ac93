"""The obstacle guard: what is commanded never drives a hunter into an obstacle."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.hunt.obstacle_guard import GuardParams, guard_setpoints
from gcs.hunt.obstacles import Cylinder, Sphere, signed_distance

PILLAR = Cylinder(center=(2.5, 2.5), radius=0.5, base=0.0, height=10.0)
P = GuardParams()


def test_far_from_obstacles_nothing_changes():
    q = np.array([[0.0, 0.0, 5.0]])
    sp = (q + 0.1, np.array([[1.0, 1.0, 0.0]]), np.array([[0.5, 0.0, 0.0]]))
    out = guard_setpoints(q, *sp, [PILLAR], P)
    for a, b in zip(out, sp, strict=True):
        np.testing.assert_array_equal(a, b)


def test_setpoint_inside_is_pushed_out_to_the_keep_out_clearance():
    q = np.array([[1.5, 2.5, 5.0]])  # 1.0 m from the axis: 0.25 m edge clearance
    pos_sp = np.array([[2.2, 2.5, 5.0]])  # 0.3 m from the axis: inside the pillar
    new_pos, _, _ = guard_setpoints(q, pos_sp, np.zeros((1, 3)), np.zeros((1, 3)), [PILLAR], P)
    clearance = signed_distance(PILLAR, new_pos)[0] - P.vehicle_radius_m
    assert clearance == pytest.approx(P.keep_out_m, abs=1e-6)
    assert new_pos[0, 1] == pytest.approx(2.5) and new_pos[0, 0] < 2.5  # straight back out west


def test_close_hunter_is_repelled_and_stops_closing_in():
    q = np.array([[1.65, 2.5, 5.0]])  # edge clearance 0.10 m < influence 0.15 m
    vel = np.array([[2.0, 1.0, 0.0]])  # 2 m/s towards the pillar, 1 m/s along it
    _, new_vel, new_acc = guard_setpoints(q, q.copy(), vel, np.zeros((1, 3)), [PILLAR], P)
    assert new_vel[0] == pytest.approx([0.0, 1.0, 0.0], abs=1e-6)
    expected = P.gain * (1 / 0.10 - 1 / P.influence_m)
    assert new_acc[0] == pytest.approx([-expected, 0.0, 0.0], abs=1e-6)


def test_repulsion_is_capped_and_works_for_spheres():
    ball = Sphere(center=(0.0, 0.0, 5.0), radius=1.0)
    q = np.array([[0.0, 1.26, 5.0]])  # touching: clearance 0.01 m
    _, _, acc = guard_setpoints(q, q.copy(), np.zeros((1, 3)), np.zeros((1, 3)), [ball], P)
    assert acc[0] == pytest.approx([0.0, P.max_accel, 0.0], abs=1e-6)
