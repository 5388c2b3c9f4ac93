"""The paper's method as a Strategy, flown by a perfect-tracking point mass."""

import numpy as np
import pytest

from gcs.hunt.avoidance import avoidance_accel
from gcs.hunt.formation import Formation, formation_offsets
from gcs.hunt.obstacles import Cylinder
from gcs.hunt.pso_strategy import PSOStrategy, PSOStrategyConfig, stretchable
from gcs.hunt.strategy import HunterState, Setpoint, Strategy, TargetState
from gcs.hunt.trajectory import TrajectoryLimits, time_parameterise

FIG5_STARTS = np.array([(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 4)], dtype=float)
FIG6_CYL = Cylinder(center=(2.5, 2.5), radius=0.5, base=0.0, height=10.0)
OFFSETS = formation_offsets("tetrahedron", 4)
DT = 0.05


def _static(_t):
    return TargetState(np.array([0.0, 0.0, 8.0]))


def _circle(t):  # Fig. 7: centre (0, 0, 8), radius 4 m, 0.1 m/s
    w = 0.1 / 4.0
    return TargetState(np.array([4 * np.cos(w * t), 4 * np.sin(w * t), 8.0]),
                       np.array([-0.1 * np.sin(w * t), 0.1 * np.cos(w * t), 0.0]))


def _fly(strategy, target_at, obstacles, seconds):
    """Perfect tracking: each hunter is where its set-point says, at its velocity."""
    pos, vel = FIG5_STARTS.copy(), np.zeros((4, 3))
    history = [pos.copy()]
    for k in range(round(seconds / DT) + 1):
        t = k * DT
        hunters = [HunterState(i + 1, pos[i], vel[i]) for i in range(4)]
        sps = strategy.step(t, hunters, target_at(t), obstacles)
        assert [sp.sysid for sp in sps] == [1, 2, 3, 4]
        pos = np.array([sp.position for sp in sps])
        vel = np.array([sp.velocity for sp in sps])
        history.append(pos.copy())
    return np.array(history), target_at(round(seconds / DT) * DT)


def test_is_a_strategy():
    assert isinstance(PSOStrategy(), Strategy)


def test_fig5_hunters_reach_their_vertices():
    strategy = PSOStrategy(seed=3)
    hist, target = _fly(strategy, _static, [], 6.0)
    np.testing.assert_array_equal(strategy.plan.assignment, [0, 1, 2, 3])
    err = np.linalg.norm(hist[-1] - (target.position + OFFSETS), axis=1)
    assert err.max() < 0.3
    lengths = np.linalg.norm(np.diff(hist, axis=0), axis=2).sum(axis=0)
    assert lengths.sum() <= 1.01 * 24.05  # straight lines, no detours
    # the set-points respect the 5 m/s limit (finite differences of positions)
    assert (np.linalg.norm(np.diff(hist, axis=0), axis=2) / DT).max() <= 5.0 * 1.01


def test_fig6_hunters_go_around_the_cylinder():
    strategy = PSOStrategy(seed=5)
    hist, target = _fly(strategy, _static, [FIG6_CYL], 6.0)
    radial = np.hypot(hist[..., 0] - 2.5, hist[..., 1] - 2.5)
    assert radial.min() >= 0.5 + 0.25
    err = np.linalg.norm(hist[-1] - (target.position + OFFSETS), axis=1)
    assert err.max() < 0.3
    lengths = np.linalg.norm(np.diff(hist, axis=0), axis=2).sum()
    assert lengths <= 1.05 * 24.14


def test_fig7_moving_target_is_encircled_without_assignment_flips():
    strategy = PSOStrategy(seed=1)
    assignments = []
    pos, vel = FIG5_STARTS.copy(), np.zeros((4, 3))
    for k in range(round(40.0 / DT) + 1):
        t = k * DT
        hunters = [HunterState(i + 1, pos[i], vel[i]) for i in range(4)]
        sps = strategy.step(t, hunters, _circle(t), [])
        pos = np.array([sp.position for sp in sps])
        vel = np.array([sp.velocity for sp in sps])
        assignments.append(tuple(strategy.plan.assignment))
    target = _circle(40.0)
    err = np.linalg.norm(pos - (target.position + OFFSETS[list(assignments[-1])]), axis=1)
    assert err.max() < 0.3
    assert len(set(assignments)) == 1  # hysteresis + capture lock: no switching
    # the target's velocity, plus the arrival push (arrive_gain 1/s) on this kinematic loop's
    # one-tick lag behind the moving vertex (0.1 m/s * 0.05 s)
    np.testing.assert_allclose(vel, np.tile(target.velocity, (4, 1)), atol=0.006)
    assert strategy.replans >= 8  # periodic replanning happened (every 5 s)


def test_reset_reproduces_the_same_setpoints():
    strategy = PSOStrategy(seed=11)
    first, _ = _fly(strategy, _static, [FIG6_CYL], 2.0)
    strategy.reset()
    second, _ = _fly(strategy, _static, [FIG6_CYL], 2.0)
    np.testing.assert_array_equal(first, second)


def test_replans_on_obstacle_change_and_target_jump():
    cfg = PSOStrategyConfig(replan_period=None)
    strategy = PSOStrategy(cfg, seed=0)
    hunters = [HunterState(i + 1, FIG5_STARTS[i]) for i in range(4)]
    target = _static(0.0)
    strategy.step(0.0, hunters, target, [])
    strategy.step(0.1, hunters, target, [])
    assert strategy.replans == 1
    strategy.step(0.2, hunters, target, [FIG6_CYL])
    assert strategy.replans == 2
    strategy.step(0.3, hunters, TargetState(np.array([0.0, 0.4, 8.0])), [FIG6_CYL])
    assert strategy.replans == 2  # below replan_distance
    strategy.step(0.4, hunters, TargetState(np.array([0.0, 0.6, 8.0])), [FIG6_CYL])
    assert strategy.replans == 3
    assert strategy.plan.time == 0.4
    np.testing.assert_array_equal(strategy.plan.target, [0.0, 0.6, 8.0])


def test_avoidance_feed_forward_and_nudge():
    # two hunters resting on their (close) vertices: only avoidance acts
    cfg = PSOStrategyConfig(formation=Formation("auto", 0.4), replan_period=None)
    strategy = PSOStrategy(cfg, seed=0)
    target = TargetState(np.array([0.0, 0.0, 5.0]))
    vertices = target.position + formation_offsets("spread", 2, 0.4)
    hunters = [HunterState(1, vertices[0]), HunterState(2, vertices[1])]
    sps = strategy.step(0.0, hunters, target, [])
    expected = avoidance_accel(vertices, np.zeros((2, 3)), cfg.avoidance)
    assert np.linalg.norm(expected[0]) > 0.5
    np.testing.assert_allclose([sp.acceleration for sp in sps], expected, atol=1e-12)
    np.testing.assert_allclose(sps[0].acceleration, -sps[1].acceleration, atol=1e-12)
    nudge = sps[0].position - hunters[0].position
    np.testing.assert_allclose(nudge, cfg.nudge_gain * expected[0], atol=1e-12)
    np.testing.assert_array_equal(sps[0].velocity, 0.0)
    assert isinstance(sps[0], Setpoint)


def test_setpoint_yaw_points_at_target():
    strategy = PSOStrategy(seed=0)
    hunters = [HunterState(i + 1, FIG5_STARTS[i]) for i in range(4)]
    sps = strategy.step(0.0, hunters, _static(0.0), [])
    assert sps[0].yaw == pytest.approx(-3 * np.pi / 4)  # from (4, 4) towards the origin
    assert sps[3].yaw == pytest.approx(np.pi / 4)
    assert strategy.step(0.1, [], _static(0.1), []) == []


# ---------------------------------------------------------------------------------------------
# moving obstacles and moving targets


def test_swept_volume_copies_along_the_track():
    from gcs.hunt.obstacles import Sphere
    from gcs.hunt.pso_strategy import swept

    ball = Sphere(center=(0.0, 2.5, 6.0), radius=0.75)
    out = swept([ball, FIG6_CYL], np.array([[1.0, 0, 0], [0, 0, 0]]), 2.0, 0.65)
    # copies at most half the inflated size (0.5 * 1.4 m = 0.7 s at 1 m/s) apart: 4 copies
    assert [o.center for o in out[:4]] == [
        pytest.approx((x, 2.5, 6.0)) for x in (0.0, 2.0 / 3.0, 4.0 / 3.0, 2.0)
    ]
    assert out[4] == FIG6_CYL and len(out) == 5  # the static cylinder as it is


def test_obstacle_velocity_is_estimated_and_a_clear_plan_kept():
    from gcs.hunt.obstacles import Sphere

    def ball(t):  # far above the hunters, moving along x at 1.5 m/s
        return [Sphere(center=(-6.0 + 1.5 * t, 0.0, 14.0), radius=0.5)]

    strategy = PSOStrategy(PSOStrategyConfig(replan_period=None), seed=2)
    pos, vel = FIG5_STARTS.copy(), np.zeros((4, 3))
    for k in range(round(4.0 / DT) + 1):
        t = k * DT
        hunters = [HunterState(i + 1, pos[i], vel[i]) for i in range(4)]
        sps = strategy.step(t, hunters, _static(t), ball(t))
        pos = np.array([sp.position for sp in sps])
        vel = np.array([sp.velocity for sp in sps])
    np.testing.assert_allclose(strategy.obstacle_velocities, [[1.5, 0.0, 0.0]], atol=1e-9)
    assert strategy.replans == 1  # the obstacle moved on every step, the plan stayed clear
    err = np.linalg.norm(pos - (_static(0).position + OFFSETS), axis=1)
    assert err.max() < 1e-9


def test_an_obstacle_moving_into_a_path_replans_that_hunter_and_is_missed():
    from gcs.hunt.obstacles import Sphere

    # a ball along x at 2 m/s through hunter 1's straight line (4,4,5) -> (1,1,9) where
    # hunter 1 would be at t = 1.08 s, (2.6, 2.6, 6.9); the first plan (no velocity known
    # yet) is clear of the ball where it is
    def ball(t):
        return [Sphere(center=(0.44 + 2.0 * t, 2.6, 6.9), radius=0.5)]

    strategy = PSOStrategy(PSOStrategyConfig(replan_period=None), seed=4)
    pos, vel = FIG5_STARTS.copy(), np.zeros((4, 3))
    clearance = np.inf
    for k in range(round(5.0 / DT) + 1):
        t = k * DT
        hunters = [HunterState(i + 1, pos[i], vel[i]) for i in range(4)]
        obs = ball(t)
        sps = strategy.step(t, hunters, _static(t), obs)
        pos = np.array([sp.position for sp in sps])
        vel = np.array([sp.velocity for sp in sps])
        c = np.array(obs[0].center)
        clearance = min(clearance, float(np.min(np.linalg.norm(pos - c, axis=1))) - 0.5)
    assert clearance > 0.25  # the vehicle radius: never touched
    err = np.linalg.norm(pos - (_static(0).position + OFFSETS), axis=1)
    assert err.max() < 0.3
    assert 2 <= strategy.replans <= 10  # re-planned for the ball, not on every step


def test_a_moving_target_is_intercepted_where_its_vertex_will_be():
    v = np.array([0.5, 0.0, 0.0])  # a straight line at constant velocity: exactly predictable

    def line(t):
        return TargetState(np.array([0.0, 0.0, 8.0]) + v * t, v)

    strategy = PSOStrategy(PSOStrategyConfig(replan_period=None), seed=1)
    pos, vel = FIG5_STARTS.copy(), np.zeros((4, 3))
    arrived = {}
    for k in range(round(5.0 / DT) + 1):
        t = k * DT
        hunters = [HunterState(i + 1, pos[i], vel[i]) for i in range(4)]
        sps = strategy.step(t, hunters, line(t), [])
        pos = np.array([sp.position for sp in sps])
        vel = np.array([sp.velocity for sp in sps])
        plan = strategy.plan
        for i, traj in enumerate(plan.trajectories):
            if i not in arrived and t >= plan.start(i) + traj.duration:
                arrived[i] = t
    assert strategy.replans == 1  # the prediction held: no re-plan while flying
    assert len(arrived) == 4
    # each trajectory ended on the vertex as it was at the trajectory's end
    plan = strategy.plan
    for i, traj in enumerate(plan.trajectories):
        t_end = plan.start(i) + traj.duration
        np.testing.assert_allclose(traj.end, line(t_end).position + OFFSETS[i], atol=1e-4)
    np.testing.assert_allclose(pos, line(5.0).position + OFFSETS, atol=1e-9)


def test_feed_forward_leads_the_tilt_horizontally_and_the_motors_vertically():
    # The acceleration is sampled ahead on the trajectory: by the tilt's lag (0.12 s) in x, y
    # and by the motors' (0.05 s) in z, so a climbing hunter does not rise before it moves
    # out (in position control that bowed Fig. 5's paths 0.23 m off the straight line).
    cfg = PSOStrategyConfig(avoidance=None, guard=None, replan_period=None)
    assert (cfg.feedforward_lead_s, cfg.feedforward_lead_z_s) == (0.12, 0.05)
    strategy = PSOStrategy(cfg, seed=2)
    hunters = [HunterState(i + 1, FIG5_STARTS[i]) for i in range(4)]
    strategy.step(0.0, hunters, _static(0.0), [])
    t = 0.4
    sps = strategy.step(t, hunters, _static(t), [])
    for i, sp in enumerate(sps):
        traj, tau = strategy.plan.trajectories[i], t - strategy.plan.start(i)
        np.testing.assert_allclose(sp.acceleration[:2], traj.sample(tau + 0.12)[2][:2])
        assert sp.acceleration[2] == pytest.approx(traj.sample(tau + 0.05)[2][2])
        # the lead matters here: the horizontal one is a different vertical acceleration
        assert abs(traj.sample(tau + 0.12)[2][2] - sp.acceleration[2]) > 0.1
    same = PSOStrategy(PSOStrategyConfig(avoidance=None, guard=None, replan_period=None,
                                         feedforward_lead_z_s=None), seed=2)
    same.step(0.0, hunters, _static(0.0), [])
    sp = same.step(t, hunters, _static(t), [])[1]
    traj, tau = same.plan.trajectories[1], t - same.plan.start(1)
    np.testing.assert_allclose(sp.acceleration, traj.sample(tau + 0.12)[2])


@pytest.mark.parametrize("synchronize", [True, False])
def test_hunters_that_start_at_rest_arrive_together_at_a_static_target(synchronize):
    strategy = PSOStrategy(PSOStrategyConfig(synchronize_arrival=synchronize), seed=3)
    hunters = [HunterState(i + 1, FIG5_STARTS[i], np.zeros(3)) for i in range(4)]
    strategy.step(0.0, hunters, _static(0.0), [])
    plan = strategy.plan
    durations = np.array([tr.duration for tr in plan.trajectories])
    lengths = np.array([p.length for p in plan.paths])
    assert np.ptp(lengths) > 0.5  # Fig. 5: paths of 5.83 m (three) and 6.56 m
    if synchronize:
        np.testing.assert_allclose(durations, durations.max(), rtol=1e-9)
    else:
        assert np.ptp(durations) > 0.2
    # the last one is not slowed: capture takes no longer
    unsynced = PSOStrategy(PSOStrategyConfig(synchronize_arrival=False), seed=3)
    unsynced.step(0.0, hunters, _static(0.0), [])
    assert durations.max() == pytest.approx(
        max(tr.duration for tr in unsynced.plan.trajectories), rel=1e-9)


@pytest.mark.parametrize("synchronize", [True, False])
def test_hunters_intercept_a_moving_target_together(synchronize):
    # Fig. 7's circling target: each early hunter re-aims at where its vertex will be at the
    # last hunter's arrival and flies there slower (unsynchronised: 2.9-3.9 s flights)
    cfg = PSOStrategyConfig(synchronize_arrival=synchronize, replan_period=None)
    strategy = PSOStrategy(cfg, seed=3)
    hunters = [HunterState(i + 1, FIG5_STARTS[i], np.zeros(3)) for i in range(4)]
    target = _circle(0.0)
    strategy.step(0.0, hunters, target, [])
    plan = strategy.plan
    durations = np.array([tr.duration for tr in plan.trajectories])
    if not synchronize:
        assert np.ptp(durations) > 0.5
        return
    np.testing.assert_allclose(durations, durations.max(), rtol=1e-9)
    # every end is the vertex where the target (constant velocity) will be at that arrival
    arrival = target.position + target.velocity * durations.max()
    for i, traj in enumerate(plan.trajectories):
        np.testing.assert_allclose(traj.end, arrival + OFFSETS[i], atol=1e-4)
    unsynced = PSOStrategy(PSOStrategyConfig(synchronize_arrival=False, replan_period=None),
                           seed=3)
    unsynced.step(0.0, hunters, target, [])
    assert durations.max() == pytest.approx(
        max(tr.duration for tr in unsynced.plan.trajectories), rel=1e-9)  # no later


@pytest.mark.parametrize("speed", [1.0, 1.5])
def test_a_fast_target_never_makes_the_synchronised_arrival_later(speed):
    # re-aiming at the vertex at the last arrival lengthens the path of a hunter the
    # target flies away from; capture must not wait longer for it, and every end stays an
    # intercept (at 2 m/s and more the intercept's refinement itself is off by > 1 cm)
    v = np.array([speed, 0.0, 0.0])
    starts = np.array([(0.6, 0.0, 8.3), (4, -4, 3), (-4, 4, 3), (-4, -4, 4)], dtype=float)
    hunters = [HunterState(i + 1, starts[i], np.zeros(3)) for i in range(4)]
    target = TargetState(np.array([0.0, 0.0, 8.0]), v)
    longest = []
    for synchronize in (True, False):
        cfg = PSOStrategyConfig(synchronize_arrival=synchronize, replan_period=None,
                                avoidance=None, guard=None)
        strategy = PSOStrategy(cfg, seed=2)
        strategy.step(0.0, hunters, target, [])
        plan = strategy.plan
        longest.append(max(tr.duration for tr in plan.trajectories))
        for i, traj in enumerate(plan.trajectories):  # every end is an intercept
            t_end = plan.start(i) + traj.duration
            np.testing.assert_allclose(traj.end, target.position + v * t_end
                                       + plan.vertex_offset(i), atol=2e-3)
    assert longest[0] <= longest[1] + 1e-9


def test_a_stretch_steps_the_start_speed_by_less_than_a_tenth():
    moving = time_parameterise(np.linspace([0.0, 0.0, 5.0], [4.0, 0.0, 5.0], 20),
                               TrajectoryLimits(jerk_time_s=0.7), v_start=0.18)
    assert stretchable(moving, 1.3 * moving.duration)  # 0.18 -> 0.14 m/s
    assert not stretchable(moving, 3.0 * moving.duration)  # 0.18 -> 0.06 m/s
    fast = time_parameterise(np.linspace([0.0, 0.0, 5.0], [4.0, 0.0, 5.0], 20),
                             TrajectoryLimits(jerk_time_s=0.7), v_start=1.0)
    assert not stretchable(fast, 1.2 * fast.duration)


def _slowest_flight_times(plan_attempts: int) -> np.ndarray:
    """Fig. 6 plans from 30 hunt starts (the starts +- 3 cm, as SITL's differ): the time
    the slowest hunter's trajectory takes, the one capture waits for."""
    rng = np.random.default_rng(7)
    worst = []
    for seed in range(30):
        strategy = PSOStrategy(
            PSOStrategyConfig(plan_attempts=plan_attempts), seed=seed)
        p = FIG5_STARTS + rng.normal(0.0, 0.03, FIG5_STARTS.shape)
        hunters = [HunterState(i + 1, p[i], np.zeros(3)) for i in range(4)]
        strategy.step(0.0, hunters, _static(0.0), [FIG6_CYL])
        worst.append(max(tr.duration for tr in strategy.plan.trajectories))
    return np.array(worst)


def test_a_detour_slowed_by_its_bends_is_planned_again():
    # one PSO run per hunter: the detour round the pillar took up to 4.04 s (the straight
    # hunters 3.49 s); the fastest of up to three: at most 3.75 s (S-curve time law: 3.53
    # and 3.37 s, 0.5 s less of extra time)
    once, default = _slowest_flight_times(1), _slowest_flight_times(3)
    assert once.max() > 3.85 > default.max()
    assert np.median(default) <= np.median(once)


@pytest.mark.parametrize("seed", [0, 4])
def test_time_scaling_flies_the_same_plan_slower_and_smoother(seed):
    # Fig. 6 (a detour, re-runs, arrival synchronisation): scaling time changes no path
    # (seed 0 re-ran different detours while the bend-loss threshold was not scaled)
    hunters = [HunterState(i + 1, FIG5_STARTS[i], np.zeros(3)) for i in range(4)]
    plans = []
    for k in (1.0, 1.2):
        strategy = PSOStrategy(PSOStrategyConfig(time_scaling=k), seed=seed)
        strategy.step(0.0, hunters, _static(0.0), [FIG6_CYL])
        plans.append(strategy.plan)
    base, slow = plans
    # the shipped trade (config comments): the minimum-jerk law, unscaled
    shipped = PSOStrategyConfig()
    assert (shipped.time_law, shipped.min_jerk_extra_s, shipped.time_scaling) == (
        "min_jerk", 1.2, 1.0)
    for b, s, pb, ps in zip(base.trajectories, slow.trajectories, base.paths, slow.paths,
                            strict=True):
        np.testing.assert_allclose(ps.points, pb.points)
        assert s.duration == pytest.approx(1.2 * b.duration, rel=1e-9)
        t = np.linspace(0.0, s.duration, 400)
        np.testing.assert_allclose(s.sample(t)[0], b.sample(t / 1.2)[0], atol=1e-9)
        a, a0 = s.sample(t)[2], b.sample(t / 1.2)[2]
        # jerk (finite differences of the acceleration) falls with k^3
        h = t[1] - t[0]
        jerk = np.linalg.norm(np.diff(a, axis=0), axis=1) / h
        jerk0 = np.linalg.norm(np.diff(a0, axis=0), axis=1) / (h / 1.2)
        assert jerk.max() == pytest.approx(jerk0.max() / 1.2**3, rel=1e-6)


def test_time_law_is_chosen_in_the_scenario():
    from mission.strategies import StrategyParamsError, strategy_params

    hunters = [HunterState(i + 1, FIG5_STARTS[i], np.zeros(3)) for i in range(4)]
    laws = {}
    for law in ("min_jerk", "s_curve"):
        strategy = PSOStrategy(strategy_params("pso", {"time_law": law}), seed=0)
        strategy.step(0.0, hunters, _static(0.0), [])
        laws[law] = strategy.plan.trajectories
    assert all(tr.min_jerk_s > 0.0 and tr.window == 0.0 for tr in laws["min_jerk"])
    # (the early S-curves stretched to the last arrival: their window grows with them)
    assert all(tr.min_jerk_s == 0.0 and tr.window >= 0.7 - 1e-9 for tr in laws["s_curve"])
    # the same arrival order, the minimum-jerk law 0.5 s later (1.2 s over the time-optimal
    # flight against the S-curve's 0.7 s window) or more where a limit stretched it
    slowest = {law: max(tr.duration for tr in trs) for law, trs in laws.items()}
    assert slowest["min_jerk"] >= slowest["s_curve"] + 0.5 - 1e-6
    with pytest.raises(StrategyParamsError, match="strategy.params.time_law"):
        strategy_params("pso", {"time_law": "quintic"})
