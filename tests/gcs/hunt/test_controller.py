"""HuntController: one GCS tick from strategy setpoints to vehicle commands."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from gcs.hunt.controller import (
    AttitudeCommand,
    HuntController,
    PositionCommand,
    VehicleFeedForward,
)
from gcs.hunt.obstacles import Obstacle
from gcs.hunt.strategy import HunterState, Setpoint, TargetState

GRAVITY = 9.80665


class FixedStrategy:
    """A strategy that asks each hunter to hold a fixed point (a stand-in, named as such)."""

    replans = 0

    def __init__(self, goals: dict[int, np.ndarray], acc: np.ndarray | None = None) -> None:
        self.goals = goals
        self.acc = np.zeros(3) if acc is None else acc
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def step(
        self,
        t: float,
        hunters: Sequence[HunterState],
        target: TargetState,
        obstacles: Sequence[Obstacle],
    ) -> list[Setpoint]:
        return [
            Setpoint(h.sysid, self.goals[h.sysid], np.zeros(3), self.acc, yaw=0.0)
            for h in hunters
        ]

    def vertex_offsets(self) -> dict[int, np.ndarray]:
        return {}

    def start_plan_later(self, delay: float) -> None:
        pass


def _hunters(*positions: tuple[float, float, float]) -> list[HunterState]:
    return [HunterState(i + 1, np.array(p)) for i, p in enumerate(positions)]


TARGET = TargetState(np.array([0.0, 0.0, 5.0]))


def test_position_mode_passes_the_setpoints_through():
    goals = {1: np.array([1.0, 2.0, 3.0]), 2: np.array([-1.0, 0.5, 4.0])}
    ctl = HuntController(FixedStrategy(goals, acc=np.array([0.1, 0.0, 0.0])), "position")
    cmds = ctl.tick(0.0, 0.05, _hunters((0, 0, 3), (0, 0, 4)), TARGET, ())
    assert set(cmds) == {1, 2}
    for sysid, goal in goals.items():
        cmd = cmds[sysid]
        assert isinstance(cmd, PositionCommand)
        np.testing.assert_array_equal(cmd.position, goal)
        np.testing.assert_array_equal(cmd.acceleration, [0.1, 0.0, 0.0])
        assert cmd.yaw == 0.0


def test_attitude_mode_hovers_level_on_the_setpoint():
    """At the setpoint, at rest: level attitude and hover thrust (0.5 for the 1 kg quad)."""
    ctl = HuntController(FixedStrategy({1: np.array([0.0, 0.0, 3.0])}), "attitude")
    cmd = ctl.tick(0.0, 0.02, _hunters((0, 0, 3)), TARGET, ())[1]
    assert isinstance(cmd, AttitudeCommand)
    assert cmd.thrust == pytest.approx(ctl.limits.hover_thrust, abs=1e-9)
    # Body z (down) along NED down: no roll, no pitch.
    w, x, y, _z = cmd.q_ned
    roll_pitch = 2.0 * np.arcsin(np.clip(np.hypot(x, y), 0.0, 1.0))
    assert roll_pitch == pytest.approx(0.0, abs=1e-9)
    assert w**2 + x**2 + y**2 + _z**2 == pytest.approx(1.0)


def test_attitude_mode_tilts_towards_a_setpoint_to_the_east():
    """A goal 1 m east: the thrust vector leans east (ENU +x = NED +y: a positive roll)."""
    ctl = HuntController(FixedStrategy({1: np.array([1.0, 0.0, 3.0])}), "attitude")
    cmd = ctl.tick(0.0, 0.02, _hunters((0, 0, 3)), TARGET, ())[1]
    w, x, y, z = cmd.q_ned
    # Rotate body -z (thrust, FRD up) into NED.
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    thrust_ned = r @ np.array([0.0, 0.0, -1.0])
    assert thrust_ned[1] > 0.05  # east component
    assert abs(thrust_ned[0]) < 1e-9  # no north component
    # Kpx * Kpv * 1 m = 0.9 m/s^2 east against g: tan(tilt) = 0.9 / g.
    tilt = np.arctan2(np.hypot(thrust_ned[0], thrust_ned[1]), -thrust_ned[2])
    gains = ctl.gains
    assert tilt == pytest.approx(np.arctan2(gains.kpx * gains.kpv * 1.0, GRAVITY), abs=2e-3)


def test_a_lost_hunter_gets_no_command_and_its_integrator_restarts():
    goals = {1: np.array([0.0, 0.0, 3.5]), 2: np.array([0.0, 0.0, 4.5])}
    ctl = HuntController(FixedStrategy(goals), "attitude")
    hunters = _hunters((0, 0, 3), (0, 0, 4))
    for k in range(20):
        ctl.tick(k * 0.02, 0.02, hunters, TARGET, ())
    wound = ctl._integral(2).copy()
    assert np.linalg.norm(wound) > 0.0
    cmds = ctl.tick(0.4, 0.02, hunters, TARGET, (), linked={1: True, 2: False})
    assert set(cmds) == {1}
    np.testing.assert_array_equal(ctl._integral(2), np.zeros(3))


def test_reset_resets_the_strategy_and_the_integrators():
    strategy = FixedStrategy({1: np.array([0.0, 0.0, 4.0])})
    ctl = HuntController(strategy, "attitude")
    ctl.tick(0.0, 0.02, _hunters((0, 0, 3)), TARGET, ())
    assert np.linalg.norm(ctl._integral(1)) > 0.0
    ctl.reset()
    assert strategy.resets == 1
    np.testing.assert_array_equal(ctl._integral(1), np.zeros(3))


def test_unknown_control_mode_is_refused():
    with pytest.raises(ValueError, match="position or attitude"):
        HuntController(FixedStrategy({}), "velocity")  # type: ignore[arg-type]


class FeedForwardStrategy(FixedStrategy):
    """The stand-in asking for the vehicle-model feed-forward, with a velocity setpoint."""

    def __init__(self, goals, acc, vel, feedforward) -> None:
        super().__init__(goals, acc)
        self.vel = vel
        self.feedforward = feedforward

    def step(self, t, hunters, target, obstacles):
        return [
            Setpoint(h.sysid, self.goals[h.sysid], self.vel, self.acc, yaw=0.0) for h in hunters
        ]


def test_feedforward_model_of_px4_drag_d_term_and_tilt():
    ff = VehicleFeedForward(drag_per_mass=1.0, vel_d_xy=0.2, vel_d_z=0.0, lift_lag_gain=0.15)
    # level: (1 + D) a + drag v, no vertical part -> no tilt correction
    np.testing.assert_allclose(ff.position(np.array([2.0, 0.0, 0.0]), np.array([3.0, 0.0, 0.0])),
                               [2.4 + 3.0, 0.0, 0.0])
    # climbing at 2 m/s^2: 15 % more for the thrust's lag, and PX4 gives (g + a_z) / g of a
    # horizontal command: asked less
    a = ff.position(np.array([1.0, 0.0, 2.0]), np.zeros(3))
    assert a[2] == pytest.approx(2.3)
    assert a[0] == pytest.approx(1.2 * GRAVITY / (GRAVITY + 2.3))
    # attitude (the GCS's own thrust mapping): drag only
    np.testing.assert_allclose(ff.attitude(np.array([1.0, 0.0, 0.0]), np.array([0.0, 2.0, 0.0])),
                               [1.0, 2.0, 0.0])


def test_feedforward_applies_only_to_a_strategy_that_asks_for_it():
    goals = {1: np.array([1.0, 2.0, 3.0])}
    acc, vel = np.array([1.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0])
    ff = VehicleFeedForward(drag_per_mass=1.0, vel_d_xy=0.2)
    plain = HuntController(FixedStrategy(goals, acc=acc), "position")
    cmd = plain.tick(0.0, 0.05, _hunters((0, 0, 3)), TARGET, ())[1]
    assert isinstance(cmd, PositionCommand)
    np.testing.assert_array_equal(cmd.acceleration, acc)  # the baselines: as they send it
    asks = HuntController(FeedForwardStrategy(goals, acc, vel, ff), "position")
    cmd = asks.tick(0.0, 0.05, _hunters((0, 0, 3)), TARGET, ())[1]
    assert isinstance(cmd, PositionCommand)
    np.testing.assert_allclose(cmd.acceleration, [1.2 + 2.0, 0.0, 0.0])
    np.testing.assert_array_equal(cmd.velocity, vel)


def test_position_control_takes_px4s_velocity_integrator_wind_up_off_the_feed_forward():
    """A hunter that stays 1 m east and 2 m north short of its set-point: PX4's velocity
    integrator winds up by I x P x (1, 2) per second; the GCS follows it from the set-point it
    sent and the measured state, and sends that much less acceleration, capped."""
    goals = {1: np.array([1.0, 2.0, 3.0])}
    zero = np.zeros(3)
    hunters = _hunters((0, 0, 3))
    free = VehicleFeedForward(vel_i_xy=0.4, pos_p_xy=1.0, windup_max=10.0, tilt_correction=False)
    ctl = HuntController(FeedForwardStrategy(goals, zero, zero, free), "position")
    accs = [ctl.tick(0.1 * k, 0.1, hunters, TARGET, ())[1].acceleration for k in range(5)]
    np.testing.assert_allclose(accs[0], zero)  # nothing sent yet: nothing wound up
    np.testing.assert_allclose(accs[4], [-0.4 * 1.0 * 0.4, -0.4 * 2.0 * 0.4, 0.0])  # 4 x 0.1 s
    # a lost link restarts the estimate (PX4's own integrator runs on, unseen)
    ctl.tick(0.5, 0.1, hunters, TARGET, (), linked={1: False})
    np.testing.assert_allclose(ctl.tick(0.6, 0.1, hunters, TARGET, ())[1].acceleration, zero)
    # the estimate never takes more than windup_max off (PX4 stops integrating when its
    # thrust saturates, the estimate does not know when)
    capped = VehicleFeedForward(vel_i_xy=0.4, pos_p_xy=1.0, windup_max=0.15,
                                tilt_correction=False)
    ctl = HuntController(FeedForwardStrategy(goals, zero, zero, capped), "position")
    for k in range(20):
        acc = ctl.tick(0.1 * k, 0.1, hunters, TARGET, ())[1].acceleration
    assert np.linalg.norm(acc[:2]) == pytest.approx(0.15)
    np.testing.assert_allclose(acc[:2] / 0.15, -np.array([1.0, 2.0]) / np.sqrt(5.0))
    # off with vel_i_xy = 0
    off = VehicleFeedForward(vel_i_xy=0.0, tilt_correction=False)
    ctl = HuntController(FeedForwardStrategy(goals, zero, zero, off), "position")
    for k in range(5):
        acc = ctl.tick(0.1 * k, 0.1, hunters, TARGET, ())[1].acceleration
    np.testing.assert_allclose(acc, zero)
