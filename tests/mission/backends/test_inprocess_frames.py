"""The in-process backend's stand-in for the MAVLink boundary: world ENU <-> each
vehicle's local NED around its own home, in both directions."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gcs.hunt.controller import AttitudeCommand, PositionCommand
from mission.backends.inprocess import InProcessBackend
from mission.scenario import find_scenario, load_scenario
from vehicle_emulator.control import AttitudeSetpoint, TrajectorySetpoint

HOMES = [(4.0, -4.0), (-2.0, 3.0)]


@pytest.fixture
def backend() -> InProcessBackend:
    world = load_scenario(find_scenario("fig5")).world_description()
    return InProcessBackend(world, HOMES)


def test_local_ned_state_is_seen_in_world_enu(backend):
    v = backend.vehicles[1]
    v.body.state = dataclasses.replace(
        v.body.state, position=(1.0, 2.0, -3.0), velocity=(0.5, -0.25, -1.0)
    )
    h1 = backend.hunters()[0]
    # ENU = home + (east = y, north = x, up = -z)
    np.testing.assert_allclose(h1.position, [4.0 + 2.0, -4.0 + 1.0, 3.0])
    np.testing.assert_allclose(h1.velocity, [-0.25, 0.5, 1.0])
    status = backend.vehicle_status()[1]
    np.testing.assert_allclose(status.position, h1.position)


def test_position_command_reaches_the_model_in_its_local_ned(backend):
    cmd = PositionCommand(
        position=np.array([5.0, -3.0, 2.0]),
        velocity=np.array([1.0, 2.0, 0.5]),
        acceleration=np.array([0.0, 0.1, -0.2]),
        yaw=0.0,  # ENU: facing east
    )
    backend.command({1: cmd})
    sp = backend.vehicles[1].commander.offboard.setpoint
    assert isinstance(sp, TrajectorySetpoint)
    assert sp.position == pytest.approx((-3.0 - -4.0, 5.0 - 4.0, -2.0))
    assert sp.velocity == pytest.approx((2.0, 1.0, -0.5))
    assert sp.acceleration == pytest.approx((0.1, 0.0, 0.2))
    assert sp.yaw == pytest.approx(math.pi / 2)  # NED: east is +90 deg from north


def test_round_trip_of_a_position_through_both_directions(backend):
    goal = np.array([-1.5, 7.25, 4.0])
    backend.command({2: PositionCommand(goal, np.zeros(3), np.zeros(3), None)})
    v = backend.vehicles[2]
    sp = v.commander.offboard.setpoint
    assert math.isnan(sp.yaw)  # None keeps the heading
    v.body.state = dataclasses.replace(v.body.state, position=sp.position)
    np.testing.assert_allclose(backend.hunters()[1].position, goal)


def test_attitude_command_is_passed_as_the_ned_quaternion(backend):
    q = np.array([0.9, 0.1, -0.2, 0.3])
    q /= np.linalg.norm(q)
    backend.command({1: AttitudeCommand(q, 0.55)})
    sp = backend.vehicles[1].commander.offboard.setpoint
    assert isinstance(sp, AttitudeSetpoint)
    assert sp.attitude == pytest.approx(tuple(q))
    assert sp.thrust == pytest.approx(0.55)


async def test_50_ms_ticks_of_4_ms_model_steps_average_50_ms(backend):
    # each 0.05 s tick is 12.5 model steps: rounded down every time it was a 48 ms,
    # 20.8 Hz hunt; the remainder carries over instead
    t0 = backend.now()
    for _ in range(20):
        await backend.advance(0.05)
    assert backend.now() - t0 == pytest.approx(1.0, abs=1e-6)
    assert backend.flown_while_computing(0.5) == 0.0  # the models wait for the GCS
