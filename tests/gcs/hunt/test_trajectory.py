"""Time parameterisation: limits by finite differences, the 1.87 s straight line."""

import math

import numpy as np
import pytest

from gcs.hunt.obstacles import Cylinder
from gcs.hunt.pso import plan_paths
from gcs.hunt.trajectory import PathCurve, TrajectoryLimits, time_parameterise

DT = 1e-3


def _line(a, b, m=100):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a + np.linspace(0.0, 1.0, m)[:, None] * (b - a)


def _finite_difference_extremes(traj):
    t = np.arange(0.0, traj.duration + DT / 2, DT)
    p, _, _ = traj.sample(t)
    v = np.diff(p, axis=0) / DT
    a = np.diff(p, n=2, axis=0) / DT**2
    return np.linalg.norm(v, axis=1).max(), np.linalg.norm(a, axis=1).max()


def _fig6_hunter1_path():
    starts = np.array([[4.0, 4.0, 5.0]])
    goals = np.array([[1.0, 1.0, 9.0]])
    cyl = Cylinder(center=(2.5, 2.5), radius=0.5, base=0.0, height=10.0)
    return plan_paths(starts, goals, [cyl], np.random.default_rng(0)).paths[0].points


def test_straight_4_36_m_takes_1_87_s():
    traj = time_parameterise(_line([4, 4, 5], [1, 1, 4]))
    d = np.sqrt(19.0)
    assert traj.length == pytest.approx(d, rel=1e-12)
    assert traj.duration == pytest.approx(1.87, abs=0.01)
    assert traj.duration == pytest.approx(2 * np.sqrt(d / 5.0), rel=1e-6)
    _, v, _ = traj.sample(traj.duration / 2)
    peak = float(np.linalg.norm(v))
    assert peak == pytest.approx(np.sqrt(5.0 * d), rel=1e-6)  # 4.67 m/s: never v_max
    assert peak < 5.0


def test_long_straight_is_trapezoidal():
    traj = time_parameterise(_line([0, 0, 0], [20, 0, 0]))
    assert traj.duration == pytest.approx(20 / 5 + 5 / 5, abs=1e-3)  # d/v + v/a
    _, v, a = traj.sample(2.5)
    np.testing.assert_allclose(v, [5.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(a, 0.0, atol=1e-9)


@pytest.mark.parametrize("limits", [TrajectoryLimits(), TrajectoryLimits(2.0, 1.5)])
def test_limits_respected_by_finite_differences(limits):
    circle = np.linspace(0, 2 * np.pi, 100)
    paths = [_fig6_hunter1_path(),
             np.column_stack([2 * np.cos(circle), 2 * np.sin(circle), 0.3 * circle]),
             _line([0, 0, 0], [20, 5, -3])]
    for path in paths:
        traj = time_parameterise(path, limits)
        v_fd, a_fd = _finite_difference_extremes(traj)
        assert v_fd <= limits.v_max * 1.001
        assert a_fd <= limits.a_max * 1.01
        t = np.linspace(0.0, traj.duration, 500)
        _, v, a = traj.sample(t)
        assert np.linalg.norm(v, axis=1).max() <= limits.v_max * 1.001
        assert np.linalg.norm(a, axis=1).max() <= limits.a_max * 1.01


def test_curvature_limits_speed_on_a_tight_circle():
    th = np.linspace(0, 2 * np.pi, 200)
    traj = time_parameterise(np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)]))
    _, v, _ = traj.sample(traj.duration / 2)
    # v^2 kappa <= 0.8 a_max with kappa = 1/m
    assert np.linalg.norm(v) == pytest.approx(np.sqrt(0.8 * 5.0), rel=2e-3)


def test_endpoints_rest_and_hold():
    path = _fig6_hunter1_path()
    traj = time_parameterise(path)
    p0, v0, _ = traj.sample(0.0)
    p1, v1, a1 = traj.sample(traj.duration)
    np.testing.assert_allclose(p0, path[0], atol=1e-12)
    np.testing.assert_allclose(p1, path[-1], atol=1e-12)
    np.testing.assert_array_equal(v0, 0.0)
    np.testing.assert_array_equal(v1, 0.0)
    p2, v2, a2 = traj.sample(traj.duration + 10.0)
    np.testing.assert_array_equal(p2, path[-1])
    np.testing.assert_array_equal(v2, 0.0)
    np.testing.assert_array_equal(a2, 0.0)


def test_vectorised_sample_matches_scalar():
    traj = time_parameterise(_fig6_hunter1_path())
    t = np.array([0.1, 0.7, 1.3, 2.0])
    p, v, a = traj.sample(t)
    assert p.shape == v.shape == a.shape == (4, 3)
    for k, tk in enumerate(t):
        pk, vk, ak = traj.sample(float(tk))
        np.testing.assert_array_equal(p[k], pk)
        np.testing.assert_array_equal(v[k], vk)
        np.testing.assert_array_equal(a[k], ak)


def test_initial_speed_is_kept():
    traj = time_parameterise(_line([0, 0, 0], [10, 0, 0]), v_start=3.0)
    _, v, _ = traj.sample(0.0)
    np.testing.assert_allclose(v, [3.0, 0.0, 0.0], atol=1e-12)
    # accelerating 3 -> 5 m/s, cruising, braking 5 -> 0: 0.4 + (10-1.6-2.5)/5 + 1.0 s
    assert traj.duration == pytest.approx(0.4 + 5.9 / 5 + 1.0, abs=1e-3)


def test_stationary_and_degenerate_paths():
    traj = time_parameterise(np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]]))
    assert traj.duration == 0.0
    p, v, a = traj.sample(np.array([0.0, 5.0]))
    np.testing.assert_array_equal(p, [[1, 2, 3], [1, 2, 3]])
    np.testing.assert_array_equal(v, 0.0)
    two = time_parameterise(np.array([[0.0, 0, 0], [1.0, 0, 0]]))
    assert two.duration == pytest.approx(2 * np.sqrt(1 / 5.0), rel=1e-9)
    with pytest.raises(ValueError, match="empty"):
        time_parameterise(np.zeros((0, 3)))


def test_invalid_limits_raise():
    with pytest.raises(ValueError):
        TrajectoryLimits(v_max=0.0)
    with pytest.raises(ValueError):
        TrajectoryLimits(lateral_frac=1.0)


def test_path_curve_interpolates_and_keeps_lines_straight():
    x = np.array([0.0, 0.5, 1.5, 2.0, 3.5])
    y = np.column_stack([np.sin(x), np.cos(x), x**2])
    curve = PathCurve.fit(x, y)
    np.testing.assert_allclose(curve(x), y, atol=1e-12)
    np.testing.assert_allclose(curve(x[[0, -1]], 2), 0.0, atol=1e-12)  # natural ends
    line = PathCurve.fit(x, np.outer(x, [1.0, -2.0, 0.5]))
    s = np.linspace(0, 3.5, 17)
    np.testing.assert_allclose(line(s), np.outer(s, [1.0, -2.0, 0.5]), atol=1e-12)
    np.testing.assert_allclose(line(s, 1), np.tile([1.0, -2.0, 0.5], (17, 1)), atol=1e-12)
    np.testing.assert_allclose(line(s, 2), 0.0, atol=1e-12)
    with pytest.raises(ValueError):
        line(s, 3)


def test_climb_and_descent_rates_are_limited():
    from gcs.hunt.trajectory import TrajectoryLimits, rest_to_rest_time, time_parameterise

    up = np.array([[0.0, 0, 2], [0, 0, 8]])  # 6 m straight up: at most 3 m/s
    lim = TrajectoryLimits()  # vz_up_max 3, vz_down_max 1.5 (PX4's defaults)
    traj = time_parameterise(up, lim)
    assert traj.duration == pytest.approx(6.0 / 3.0 + 3.0 / 5.0, abs=1e-6)
    vz = traj.sample(np.linspace(0, traj.duration, 400))[1][:, 2]
    assert vz.max() <= 3.0 + 1e-9
    down = time_parameterise(up[::-1], lim)  # 6 m down at 1.5 m/s
    assert down.duration == pytest.approx(6.0 / 1.5 + 1.5 / 5.0, abs=5e-3)  # knot spacing
    free = time_parameterise(up, TrajectoryLimits(vz_up_max=None))
    assert free.duration == pytest.approx(rest_to_rest_time(6.0, lim), abs=1e-3)  # 2.2 s
    # a 45-degree climb: the vertical rate binds at 3 / sin(45 deg) = 4.24 m/s along the path
    slope = time_parameterise(np.array([[0.0, 0, 0], [8, 0, 8]]), lim)
    v = np.linalg.norm(slope.sample(np.linspace(0, slope.duration, 400))[1], axis=1)
    assert v.max() == pytest.approx(3.0 * math.sqrt(2.0), abs=1e-6)
    with pytest.raises(ValueError, match="vz_up_max"):
        TrajectoryLimits(vz_up_max=0.0)


def _jerk_limited(v_start: float = 0.0):
    limits = TrajectoryLimits(jerk_time_s=0.3)
    plain = time_parameterise(np.linspace([4.0, 4.0, 5.0], [1.0, 1.0, 4.0], 50),
                              TrajectoryLimits(), v_start=v_start)
    traj = time_parameterise(np.linspace([4.0, 4.0, 5.0], [1.0, 1.0, 4.0], 50), limits,
                             v_start=v_start)
    return plain, traj


def test_jerk_window_makes_an_s_curve_that_ends_at_rest_on_the_end():
    plain, traj = _jerk_limited()
    assert traj.duration == pytest.approx(plain.duration + 0.3)  # 1.87 s + W from rest
    t = np.linspace(0.0, traj.duration + 0.5, 6001)
    p, v, a = traj.sample(t)
    h = t[1] - t[0]
    np.testing.assert_allclose(p[0], [4.0, 4.0, 5.0], atol=1e-9)
    assert np.linalg.norm(v[0]) == 0.0 and np.linalg.norm(a[0]) < 1e-9
    np.testing.assert_allclose(p[-1], [1.0, 1.0, 4.0], atol=1e-12)
    end = t >= traj.duration
    assert np.all(np.linalg.norm(v[end], axis=1) == 0.0)
    assert np.linalg.norm(p[end] - [1.0, 1.0, 4.0], axis=1).max() < 1e-9
    # consistent derivatives; the limits hold; |jerk| <= 2 a_max / W
    np.testing.assert_allclose(np.gradient(p, h, axis=0)[2:-2], v[2:-2], atol=2e-3)
    np.testing.assert_allclose(np.gradient(v, h, axis=0)[2:-2], a[2:-2], atol=2e-2)
    assert np.linalg.norm(a, axis=1).max() <= 5.0 + 1e-9
    assert np.linalg.norm(v, axis=1).max() <= 5.0
    jerk = np.linalg.norm(np.diff(a, axis=0), axis=1) / h
    assert jerk.max() <= 2.0 * 5.0 / 0.3 * 1.01
    # the path is the plain one: same length along the samples
    assert np.linalg.norm(np.diff(p, axis=0), axis=1).sum() == pytest.approx(plain.length, rel=1e-3)


def test_jerk_window_from_a_moving_start_is_continuous():
    _, traj = _jerk_limited(v_start=3.0)
    p, v, _ = traj.sample(0.0)
    assert np.linalg.norm(p - [4.0, 4.0, 5.0]) < 0.02  # within centimetres of the start
    assert np.linalg.norm(v) == pytest.approx(3.0, rel=0.1)
    t = np.linspace(0.0, traj.duration, 3001)
    pos, vel, _ = traj.sample(t)
    np.testing.assert_allclose(np.gradient(pos, t[1] - t[0], axis=0)[2:-2], vel[2:-2], atol=5e-3)


def test_stretched_flies_the_same_path_slower_to_the_given_duration():
    _, traj = _jerk_limited()
    k = 1.5
    slow = traj.stretched(k * traj.duration)
    assert slow.duration == pytest.approx(k * traj.duration)
    t = np.linspace(0.0, slow.duration + 0.2, 801)
    p, v, a = slow.sample(t)
    p0, v0, a0 = traj.sample(t / k)
    np.testing.assert_allclose(p, p0, atol=1e-12)
    np.testing.assert_allclose(v, v0 / k, atol=1e-12)
    np.testing.assert_allclose(a, a0 / k**2, atol=1e-12)
    # the peak jerk falls with k^3: the window grows k times as the acceleration falls k^2
    h = t[1] - t[0]
    jerk = np.linalg.norm(np.diff(a, axis=0), axis=1).max() / h
    assert jerk <= 2.0 * 5.0 / 0.3 / k**3 * 1.01
    np.testing.assert_allclose(p[-1], [1.0, 1.0, 4.0], atol=1e-12)
    assert traj.stretched(0.5 * traj.duration) is traj  # never faster than planned


def test_time_scaled_limits_fly_the_same_path_k_times_slower():
    # a climbing bend: the curvature limit, the climb-rate cap and the jerk window all act
    s = np.linspace(0.0, 1.0, 80)[:, None]
    pts = np.hstack([4.0 * np.cos(1.5 * s), 4.0 * np.sin(1.5 * s), 3.0 + 4.0 * s])
    limits = TrajectoryLimits(jerk_time_s=0.7)
    k = 1.25
    base = time_parameterise(pts, limits)
    slow = time_parameterise(pts, limits.time_scaled(k))
    assert slow.duration == pytest.approx(k * base.duration, rel=1e-9)
    t = np.linspace(0.0, slow.duration, 1001)
    p, v, a = slow.sample(t)
    p0, v0, a0 = base.sample(t / k)
    np.testing.assert_allclose(p, p0, atol=1e-9)
    np.testing.assert_allclose(v, v0 / k, atol=1e-9)
    np.testing.assert_allclose(a, a0 / k**2, atol=1e-9)
    assert np.abs(v[:, 2]).max() <= 3.0 / k + 1e-9  # MPC_Z_VEL_MAX_UP, slowed too
    assert limits.time_scaled(1.0) is limits
    with pytest.raises(ValueError, match="time scaling"):
        limits.time_scaled(0.9)


MIN_JERK = TrajectoryLimits(jerk_time_s=0.7, min_jerk_extra_s=1.2)


def test_min_jerk_law_is_the_quintic_ending_at_rest_on_the_end():
    pts = np.linspace([4.0, 4.0, 5.0], [1.0, 1.0, 4.0], 50)
    plain = time_parameterise(pts)
    traj = time_parameterise(pts, MIN_JERK)
    assert traj.duration == pytest.approx(plain.duration + 1.2)  # 1.93 s time-optimal + 1.2
    assert MIN_JERK.flight_time(plain.length) == pytest.approx(traj.duration, rel=1e-3)
    t = np.linspace(0.0, traj.duration + 0.5, 8001)
    p, v, a = traj.sample(t)
    h = t[1] - t[0]
    np.testing.assert_allclose(p[0], [4.0, 4.0, 5.0], atol=1e-9)
    np.testing.assert_allclose(p[-1], [1.0, 1.0, 4.0], atol=1e-12)
    assert np.linalg.norm(a[0]) < 1e-9 and np.linalg.norm(v[t >= traj.duration], axis=1).max() == 0
    np.testing.assert_allclose(np.gradient(p, h, axis=0)[2:-2], v[2:-2], atol=2e-4)
    np.testing.assert_allclose(np.gradient(v, h, axis=0)[2:-2], a[2:-2], atol=2e-3)
    # the quintic's peak speed 1.875 L / T and its integrated squared jerk 720 L^2 / T^5:
    # the least any time law of that duration has (the S-curve stretched to it: 1.75 x)
    length, dur = plain.length, traj.duration
    assert np.linalg.norm(v, axis=1).max() == pytest.approx(1.875 * length / dur, rel=1e-4)
    jerk = np.diff(a, axis=0) / h
    squared = float(np.sum(jerk**2) * h)
    assert squared == pytest.approx(720.0 * length**2 / dur**5, rel=1e-3)
    s_curve = time_parameterise(pts, TrajectoryLimits(jerk_time_s=0.7)).stretched(dur)
    a_s = s_curve.sample(t)[2]
    assert float(np.sum((np.diff(a_s, axis=0) / h) ** 2) * h) > 1.6 * squared
    # stretched and time-scaled like the S-curve: the same points k times later
    k = 1.3
    slow = traj.stretched(k * dur)
    np.testing.assert_allclose(slow.sample(k * t)[0], p, atol=1e-9)
    scaled = time_parameterise(pts, MIN_JERK.time_scaled(k))
    assert scaled.duration == pytest.approx(k * dur, rel=1e-9)
    np.testing.assert_allclose(scaled.sample(k * t)[0], p, atol=1e-9)


def test_min_jerk_law_keeps_the_curvature_limit_or_gives_way_to_the_s_curve():
    # a quarter circle of radius 1 m: v^2 / r <= 0.8 a_max caps the speed at 2 m/s
    th = np.linspace(0.0, np.pi / 2, 60)
    arc = np.column_stack([np.cos(th), np.sin(th), np.full_like(th, 5.0)])
    traj = time_parameterise(arc, MIN_JERK)
    assert traj.min_jerk_s > 0.0  # 1.57 m at up to 2 m/s: the quintic still fits
    v = np.linalg.norm(traj.sample(np.linspace(0.0, traj.duration, 2001))[1], axis=1)
    assert v.max() <= 2.0 * (1.0 + 1e-3)
    # a long straight with a tight bend mid-way: the quintic would have to fly all of it
    # slowly; the S-curve slows at the bend alone
    th = np.linspace(np.pi, np.pi / 2, 30)
    corner = np.column_stack([0.05 * np.cos(th), 0.05 * np.sin(th) - 0.05, np.full(30, 5.0)])
    bend = np.vstack([np.linspace([-6.0, -6.0, 5.0], [-1.0, -0.05, 5.0], 30), corner[1:],
                      np.linspace([0.0, 0.0, 5.0], [6.0, 0.0, 5.0], 30)[1:]])
    slow = time_parameterise(bend, MIN_JERK)
    assert slow.min_jerk_s == 0.0 and slow.window == pytest.approx(0.7)


def test_min_jerk_law_from_a_moving_start():
    line = np.linspace([0.0, 0.0, 5.0], [6.0, 0.0, 5.0], 20)
    traj = time_parameterise(line, MIN_JERK, v_start=1.0)
    assert traj.min_jerk_s > 0.0
    t = np.linspace(0.0, traj.duration, 2001)
    p, v, a = traj.sample(t)
    np.testing.assert_allclose(v[0], [1.0, 0.0, 0.0], atol=1e-12)  # no velocity step
    assert np.linalg.norm(a[0]) < 1e-9
    assert v[:, 0].min() >= 0.0 and p[:, 0].max() <= 6.0 + 1e-9  # neither backs nor overshoots
    # too fast for the length: the quintic would overshoot and back up; the S-curve flies it
    short = time_parameterise(np.linspace([0.0, 0.0, 5.0], [1.0, 0.0, 5.0], 10), MIN_JERK,
                              v_start=2.0)
    assert short.min_jerk_s == 0.0 and short.window > 0.0


@pytest.mark.parametrize("length", [1.0, 4.35, 6.6, 13.0, 15.0, 16.0, 20.0])
def test_flight_time_is_the_duration_of_the_law_flown(length):
    # past 12.5 m the quintic's peak speed 1.875 L / T would pass v_max; from 16 m on it
    # would be stretched by more than MIN_JERK_MAX_STRETCH and the S-curve flies the line
    line = np.array([[0.0, 0.0, 5.0], [length, 0.0, 5.0]])
    traj = time_parameterise(line, MIN_JERK)
    assert MIN_JERK.flight_time(length) == pytest.approx(traj.duration, rel=1.5e-3)
    assert (traj.min_jerk_s > 0.0) == (length < 16.0)
    s_curve = time_parameterise(line, TrajectoryLimits(jerk_time_s=0.7))
    assert MIN_JERK.flight_time(length, min_jerk=False) == pytest.approx(s_curve.duration, rel=1e-3)
