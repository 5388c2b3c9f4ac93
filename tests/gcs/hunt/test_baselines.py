"""The two baselines (flocking, sliding mode) on the paper's figures, with a point-mass plant.

The plant is a double integrator tracking the set-points like a PD position
controller with acceleration feed-forward: ``a = a_ff + kp (p_sp - q) + kd (v_sp - v)``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gcs.hunt.flocking import (
    FlockingParams,
    FlockingStrategy,
    flocking_accel,
    predict_crossings,
)
from gcs.hunt.obstacles import Cylinder, signed_distance
from gcs.hunt.reference import params_from_mapping
from gcs.hunt.sliding_mode import SlidingModeParams, SlidingModeStrategy
from gcs.hunt.strategy import HunterState, Strategy, TargetState
from mission.scenario import StrategySpec, find_scenario, load_scenario
from mission.strategies import AVAILABLE, StrategyUnavailable, make_strategy

FIG4_STARTS = [(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 5)]
FIG5_STARTS = [(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 4)]
PILLAR = Cylinder(center=(2.5, 2.5), radius=0.5, base=0.0, height=10.0)


def static(p):
    p = np.asarray(p, dtype=float)
    return lambda t: (p, np.zeros(3))


def circle(t, centre=(0.0, 0.0, 8.0), r=4.0, speed=0.1):
    w = speed / r
    c, s = np.cos(w * t), np.sin(w * t)
    return (np.array([centre[0] + r * c, centre[1] + r * s, centre[2]]),
            np.array([-speed * s, speed * c, 0.0]))


def simulate(strategy, starts, target_fn, obstacles=(), duration=20.0, dt=0.02,
             kp=6.0, kd=5.0):
    """Closed loop at ``1/dt`` Hz; returns times (K+1,), positions (K+1, n, 3), targets."""
    q = np.array(starts, dtype=float)
    v = np.zeros_like(q)
    times, path, targets = [0.0], [q.copy()], [target_fn(0.0)[0]]
    for k in range(int(round(duration / dt))):
        t = k * dt
        tp, tv = target_fn(t)
        hunters = [HunterState(i + 1, q[i], v[i]) for i in range(len(q))]
        sps = strategy.step(t, hunters, TargetState(tp, tv), obstacles)
        assert [s.sysid for s in sps] == [h.sysid for h in hunters]
        p_sp = np.array([s.position for s in sps])
        v_sp = np.array([s.velocity for s in sps])
        a_sp = np.array([s.acceleration for s in sps])
        a = a_sp + kp * (p_sp - q) + kd * (v_sp - v)
        v = v + a * dt
        q = q + v * dt
        times.append(t + dt)
        path.append(q.copy())
        targets.append(target_fn(t + dt)[0])
    return np.array(times), np.array(path), np.array(targets)


def vertex_errors(strategy, path, targets):
    offsets = strategy.vertex_offsets()
    o = np.array([offsets[i + 1] for i in range(path.shape[1])])
    return np.linalg.norm(path - (targets[:, None, :] + o), axis=2)


def lengths(path):
    return np.linalg.norm(np.diff(path, axis=0), axis=2).sum(axis=0)


def min_separation(path):
    n = path.shape[1]
    return min(float(np.linalg.norm(path[:, i] - path[:, j], axis=1).min())
               for i in range(n) for j in range(i + 1, n))


# ------------------------------------------------------------------------- protocol


@pytest.mark.parametrize("cls", [FlockingStrategy, SlidingModeStrategy])
def test_protocol_and_empty(cls):
    s = cls()
    assert isinstance(s, Strategy)
    assert s.vertex_offsets() == {}
    assert s.step(0.0, [], TargetState((0, 0, 3)), ()) == []


@pytest.mark.parametrize("cls", [FlockingStrategy, SlidingModeStrategy])
def test_deterministic_and_reset(cls):
    s = cls()
    _, a, _ = simulate(s, FIG4_STARTS, static((0, 0, 3)), duration=2.0)
    s.reset()
    assert s.vertex_offsets() == {}
    _, b, _ = simulate(s, FIG4_STARTS, static((0, 0, 3)), duration=2.0)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("cls", [FlockingStrategy, SlidingModeStrategy])
def test_first_setpoint_is_where_the_hunter_is_and_limits_hold(cls):
    s = cls()
    target = TargetState((0, 0, 3))
    hunters = [HunterState(i + 1, p) for i, p in enumerate(FIG4_STARTS)]
    sps = s.step(10.0, hunters, target, ())
    for sp, h in zip(sps, hunters, strict=True):
        np.testing.assert_allclose(sp.position, h.position)
        assert np.linalg.norm(sp.acceleration) <= s.limits.a_max + 1e-9
    sps = s.step(10.5, hunters, target, ())
    for sp in sps:
        assert np.linalg.norm(sp.velocity) <= s.limits.v_max + 1e-9
    # vertices: the paper's assignment (agent i -> V_i) on the paper's starts
    offsets = s.vertex_offsets()
    np.testing.assert_allclose(np.array([offsets[i] for i in (1, 2, 3, 4)]),
                               s.formation.offsets(4))


# ------------------------------------------------------------------------- flocking


def test_flocking_fig4_converges():
    s = FlockingStrategy()
    times, path, targets = simulate(s, FIG4_STARTS, static((0, 0, 3)), duration=12.0)
    err = vertex_errors(s, path, targets)
    assert np.all(err[-1] < 0.3)
    assert np.all(err[times > 8.0] < 0.3)
    assert min_separation(path) > 0.5
    total = lengths(path).sum()
    assert 17.4 < total < 40.0  # at least the straight lines (17.44 m)


def test_flocking_ignores_obstacles():
    a = FlockingStrategy()
    b = FlockingStrategy()
    _, pa, _ = simulate(a, FIG4_STARTS, static((0, 0, 3)), duration=2.0)
    _, pb, _ = simulate(b, FIG4_STARTS, static((0, 0, 3)), obstacles=(PILLAR,), duration=2.0)
    np.testing.assert_array_equal(pa, pb)


def test_crossing_prediction():
    prm = FlockingParams()
    # head-on at the same height, 0.3 m apart sideways: downwash predicted
    q = np.array([[-3.0, 0.0, 5.0], [3.0, 0.3, 5.0]])
    goals = np.array([[3.0, 0.0, 5.0], [-3.0, 0.3, 5.0]])
    h_ij, dz = predict_crossings(q, goals, prm, v_max=5.0)
    expect = prm.h_min + (prm.h_max - prm.h_min) * (1.0 - 0.3 / prm.r_a)
    assert h_ij[0, 1] == pytest.approx(expect) and h_ij[1, 0] == pytest.approx(expect)
    assert dz[0, 1] == pytest.approx(0.0)
    # already 3 m apart vertically: no downwash (gap beyond the cylinder height)
    q2, g2 = q.copy(), goals.copy()
    q2[1, 2] = g2[1, 2] = 8.0
    assert np.all(predict_crossings(q2, g2, prm, 5.0)[0] == 0.0)
    # parallel paths 2 m apart: none
    g3 = np.array([[3.0, 0.0, 5.0], [9.0, 2.0, 5.0]])
    q3 = np.array([[-3.0, 0.0, 5.0], [3.0, 2.0, 5.0]])
    assert np.all(predict_crossings(q3, g3, prm, 5.0)[0] == 0.0)
    # the vertical command: lower index up, higher down, antisymmetric
    u = flocking_accel(q, np.zeros_like(q), goals, prm)
    assert u[0, 2] > 0.0 and u[1, 2] == pytest.approx(-u[0, 2])


def test_flocking_crossing_separates_vertically():
    """Two hunters swapping sides at one height: they rise/sink apart and never collide."""
    prm = FlockingParams()
    q = np.array([[-3.0, 0.0, 5.0], [3.0, 0.2, 5.0]])
    goals = np.array([[3.0, 0.0, 5.0], [-3.0, 0.2, 5.0]])
    v = np.zeros_like(q)
    dt = 0.01
    gaps, seps = [], []
    for _ in range(1500):
        a = np.clip(flocking_accel(q, v, goals, prm), -5.0, 5.0)
        v = v + a * dt
        q = q + v * dt
        dxy = np.linalg.norm(q[0, :2] - q[1, :2])
        seps.append(np.linalg.norm(q[0] - q[1]))
        if dxy < prm.r_a:
            gaps.append(abs(q[0, 2] - q[1, 2]))
    assert min(seps) > 0.5
    assert gaps and max(gaps) > prm.h_min
    np.testing.assert_allclose(q, goals, atol=0.05)


# ------------------------------------------------------------------------- sliding mode


def test_sliding_mode_fig5_converges():
    s = SlidingModeStrategy()
    times, path, targets = simulate(s, FIG5_STARTS, static((0, 0, 8)), duration=12.0)
    err = vertex_errors(s, path, targets)
    assert np.all(err[times > 8.0] < 0.3)
    assert min_separation(path) > 0.5
    assert 24.0 < lengths(path).sum() < 60.0  # lower bound 24.05 m


def test_sliding_mode_fig6_avoids_the_cylinder():
    s = SlidingModeStrategy()
    times, path, targets = simulate(s, FIG5_STARTS, static((0, 0, 8)), obstacles=(PILLAR,),
                                    duration=14.0)
    err = vertex_errors(s, path, targets)
    assert np.all(err[times > 10.0] < 0.3)
    clearance = signed_distance(PILLAR, path.reshape(-1, 3))
    assert clearance.min() > 0.25
    assert min_separation(path) > 0.5
    assert 24.1 < lengths(path).sum() < 70.0  # lower bound 24.14 m


def test_sliding_mode_fig7_tracks_the_circling_target():
    s = SlidingModeStrategy()
    times, path, targets = simulate(s, FIG5_STARTS, circle, duration=30.0)
    err = vertex_errors(s, path, targets)
    assert err[times > 10.0].mean() < 0.5
    assert np.all(err[times > 10.0] < 0.3)
    assert min_separation(path) > 0.5


def test_sliding_mode_target_acceleration_estimate():
    s = SlidingModeStrategy()
    hunters = [HunterState(1, (1.0, 1.0, 1.0))]
    for k in range(200):  # constant 1 m/s^2 along x
        s.step(0.05 * k, hunters, TargetState((0, 0, 0), (0.05 * k, 0, 0)), ())
    np.testing.assert_allclose(s._a_target, [1.0, 0.0, 0.0], atol=1e-3)


# ------------------------------------------------------------------------- factory


@pytest.mark.parametrize(("name", "cls"), [("flocking", FlockingStrategy),
                                            ("sliding_mode", SlidingModeStrategy)])
def test_make_strategy_builds_from_a_scenario(name, cls):
    assert name in AVAILABLE
    scenario = load_scenario(find_scenario("fig4")).with_overrides(strategy=name)
    strategy = make_strategy(scenario)
    assert isinstance(strategy, cls)
    assert strategy.formation == scenario.formation
    assert strategy.limits.v_max == scenario.limits.v_max
    assert strategy.limits.a_max == scenario.limits.a_max
    assert strategy.arena == (tuple(scenario.arena.bounds.lower),
                              tuple(scenario.arena.bounds.upper))


def test_make_strategy_reads_and_checks_params():
    base = load_scenario(find_scenario("fig6")).with_overrides(strategy="sliding_mode")
    s = make_strategy(replace(base, strategy=StrategySpec(
        "sliding_mode", {"k1": 2, "avoidance": {"c1_xy": 1.0}})))
    assert s.params.k1 == 2.0 and s.params.avoidance.c1_xy == 1.0
    f = make_strategy(replace(base, strategy=StrategySpec("flocking", {"c1": 1.5})))
    assert f.params.c1 == 1.5
    for name, params, key in [
        ("flocking", {"c1": 1.0, "bogus": 1}, "bogus"),
        ("sliding_mode", {"lambda": 1.0}, "lambda"),
        ("sliding_mode", {"avoidance": {"nope": 1}}, "avoidance.nope"),
    ]:
        with pytest.raises(ValueError, match=rf"strategy\.params\.{key}"):
            make_strategy(replace(base, strategy=StrategySpec(name, params)))
    with pytest.raises(StrategyUnavailable, match="k1"):
        make_strategy(replace(base, strategy=StrategySpec("sliding_mode", {"k1": "fast"})))
    with pytest.raises(ValueError):
        params_from_mapping(SlidingModeParams, {"phi": -1.0})
    with pytest.raises(ValueError, match="c2"):
        params_from_mapping(FlockingParams, {"c2": True})


def test_pso_branch_unchanged():
    from gcs.hunt.pso_strategy import PSOStrategy

    assert isinstance(make_strategy(load_scenario(find_scenario("fig4"))), PSOStrategy)


def test_pso_obstacle_margin_follows_the_control_mode_unless_the_table_sets_it():
    # room for the tracking error: 0.25 m in position control, 0.4 m in attitude control
    # (the GCS's cascade PI cuts Fig. 6's curve by 0.15 m, position control by 0.09 m)
    fig6 = load_scenario(find_scenario("fig6"))
    assert make_strategy(fig6).config.pso.safety_margin == 0.25
    assert make_strategy(fig6, "attitude").config.pso.safety_margin == 0.4
    assert make_strategy(fig6.with_overrides(control="attitude")).config.pso.safety_margin == 0.4
    own = replace(fig6, strategy=StrategySpec("pso", {"safety_margin": 0.3}))
    assert make_strategy(own, "attitude").config.pso.safety_margin == 0.3


def test_pso_vertical_lead_follows_the_control_mode_unless_the_table_sets_it():
    # position control: the motors' lag (0.05 s); attitude control: the horizontal lead
    fig5 = load_scenario(find_scenario("fig5"))
    assert make_strategy(fig5).config.feedforward_lead_z_s == 0.05
    assert make_strategy(fig5, "attitude").config.feedforward_lead_z_s is None
    own = replace(fig5, strategy=StrategySpec("pso", {"feedforward_lead_z_s": 0.02}))
    assert make_strategy(own, "attitude").config.feedforward_lead_z_s == 0.02


def test_a_bad_params_table_error_survives_a_process_pool():
    import pickle

    from mission.strategies import StrategyParamsError, strategy_params

    with pytest.raises(StrategyParamsError) as info:
        strategy_params("pso", {"n_particles": 1})
    back = pickle.loads(pickle.dumps(info.value))
    assert (back.key, str(back)) == (info.value.key, str(info.value))
    assert back.key == "strategy.params.n_particles"
