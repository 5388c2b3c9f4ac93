"""Time parameterisation of a sampled path under speed and acceleration limits.

The geometric path is the (natural) cubic spline ``p(s)`` through the samples,
parameterised by cumulative chord length ``s`` (close to arc length for a
finely sampled smooth path). The speed profile ``v(s)`` is the classic
forward/backward pass on the samples:

- speed limit ``v <= v_max`` and curvature limit ``v**2 * kappa <= lateral_frac * a_max``;
- climb and descent rates ``v * t_z <= vz_up_max`` and ``-v * t_z <= vz_down_max``
  (``t_z`` the vertical part of the unit tangent; the vehicles clamp them);
- tangential acceleration limited by the friction circle,
  ``|s''| <= sqrt(a_max**2 - (kappa v**2)**2)``, so the total acceleration
  ``|p'' v**2 + p' s''|`` stays within ``a_max`` (kappa taken as the largest
  curvature around the segment);
- rest at the end; at the start ``v_start`` (the current speed along the path,
  default 0), lowered if the path is too short to stop.

Between samples the tangential acceleration is constant, so ``v**2`` is
linear in ``s`` and a straight path gets the exact trapezoidal / triangular
profile: 4.36 m at a_max 5 m/s^2 takes ``2 sqrt(d / a) = 1.87 s``.
Before ``t = 0`` the trajectory is at the start (with ``v_start``), after the
end it holds the end point at rest.

Jerk limit (``TrajectoryLimits.jerk_time_s`` = ``W`` > 0): that profile has steps in its
acceleration (0 -> a_max at the start, +a_max -> -a_max at the switch, -a_max -> 0 at the
end), which a multicopter cannot follow: its tilt takes a few tenths of a second to change,
so it falls behind and reaches the end still moving or short of it. The time law is then
the profile's arc length ``s(t)`` averaged over a moving window of ``W`` (a box FIR, the
classic S-curve smoothing of CNC trajectory generators): ``s_W(t) = (1/W) integral of
s over [t + sigma - W, t + sigma]``. Its speed and acceleration are window differences of
``s`` and ``v``, so every acceleration step becomes a linear ramp of duration ``W``
(|jerk| <= 2 a_max / W), the speed and tangential acceleration never exceed the profile's,
the path is the same, and it ends at rest exactly at the end point, ``W - sigma`` later.
From rest ``sigma = 0`` (it starts at rest at the start); a trajectory that starts moving
(a replan in flight, ``v_start`` > 0) extends ``s`` backwards at ``v_start`` and shifts the
window by ``sigma = (W / 2) min(1, v_start / 1 m/s)``, so its first sample is within a few
centimetres of the start at about ``v_start``.

Minimum-jerk time law (``TrajectoryLimits.min_jerk_extra_s`` = ``E``, not None): the arc
length is the quintic in time that minimises the integrated squared jerk between rest (or
``v_start``, zero acceleration) at the start and rest at the end,
``s = L q(u) + v_start T h(u)`` with ``u = t / T``, ``q = 10 u^3 - 15 u^4 + 6 u^5`` and
``h = u (1 - u)^3 (1 + 3 u)``. It lasts ``T`` = the profile's time-optimal duration plus
``E``, longer if it must be to keep within every limit above (checked along the path; the
quintic's speed peaks mid-way, 1.875 L / T, where a bend may cap it). Where no such ``T``
exists (``v_start`` so high for the length that the quintic would back up or overshoot)
the S-curve above is flown instead, and also where the limits would stretch the quintic
beyond :data:`MIN_JERK_MAX_STRETCH` of that (a tight bend mid-path, where the quintic's
speed peaks, slows all of it; the S-curve slows at the bend alone). Why: for one duration
no time law has less jerk (``720 L^2 / T^5`` integrated; the S-curve stretched to the same
duration has 1.4 to 3 times as much for 1 to 20 m), and a hunter counts as arrived once
within the capture radius, so its last tenths of a metre, which the quintic flies slowly,
overlap the capture hold: at the same capture time it flies longer and smoother than the
S-curve
(``bench/bench_time_law.py``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_banded

_MIN_STEP = 1e-9
_SHIFT_FULL_SPEED = 1.0  # m/s: from this start speed on the window is shifted by W / 2


@dataclass(frozen=True, eq=False)
class PathCurve:
    """Natural cubic spline ``p(s)`` (3-D) through knots ``x`` (K,), coefficients (K-1, 4, 3).

    On ``[x_k, x_k+1]``: ``p = c0 + c1 u + c2 u^2 + c3 u^3`` with ``u = s - x_k``.
    (A small own implementation: constructing scipy's CubicSpline costs ~0.4 ms,
    the largest part of a replan.)
    """

    x: np.ndarray
    coeffs: np.ndarray = field(repr=False)

    @staticmethod
    def fit(x: np.ndarray, y: np.ndarray) -> PathCurve:
        """Interpolate ``y`` (K, 3) at strictly increasing ``x`` (K,), K >= 2."""
        h = np.diff(x)
        slope = np.diff(y, axis=0) / h[:, None]
        m = np.zeros_like(y)  # second derivatives; natural ends: 0
        if x.size > 2:
            ab = np.zeros((3, x.size - 2))
            ab[0, 1:] = h[1:-1]
            ab[1] = 2.0 * (h[:-1] + h[1:])
            ab[2, :-1] = h[1:-1]
            m[1:-1] = solve_banded((1, 1), ab, 6.0 * np.diff(slope, axis=0))
        c = np.empty((h.size, 4, y.shape[1]))
        c[:, 0] = y[:-1]
        c[:, 1] = slope - h[:, None] * (2.0 * m[:-1] + m[1:]) / 6.0
        c[:, 2] = 0.5 * m[:-1]
        c[:, 3] = (m[1:] - m[:-1]) / (6.0 * h[:, None])
        return PathCurve(x=x, coeffs=c)

    def __call__(self, s: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """Value (nu = 0) or derivative nu (1, 2) at ``s``: (..., 3)."""
        s = np.asarray(s, dtype=float)
        k = np.clip(np.searchsorted(self.x, s, side="right") - 1, 0, self.x.size - 2)
        u = (s - self.x[k])[..., None]
        c = self.coeffs[k]
        if nu == 0:
            return c[..., 0, :] + u * (c[..., 1, :] + u * (c[..., 2, :] + u * c[..., 3, :]))
        if nu == 1:
            return c[..., 1, :] + u * (2.0 * c[..., 2, :] + 3.0 * u * c[..., 3, :])
        if nu == 2:
            return 2.0 * c[..., 2, :] + 6.0 * u * c[..., 3, :]
        raise ValueError(f"derivative order must be 0, 1 or 2, got {nu}")


@dataclass(frozen=True)
class TrajectoryLimits:
    """Limits (paper: v_max 5 m/s, a_max 5 m/s^2); lateral_frac of a_max may be centripetal.

    ``vz_up_max`` / ``vz_down_max`` (m/s, None: no limit) cap the climb and descent rates:
    the vehicles' own position controllers clamp them (PX4's MPC_Z_VEL_MAX_UP 3 m/s and
    MPC_Z_VEL_MAX_DN 1.5 m/s by default), and a trajectory that climbs faster is flown late
    and off the path. Defaults: PX4's.
    """

    v_max: float = 5.0
    a_max: float = 5.0
    lateral_frac: float = 0.8
    vz_up_max: float | None = 3.0
    vz_down_max: float | None = 1.5
    jerk_time_s: float = 0.0  # moving-average window of the time law (module docstring)
    # the minimum-jerk time law: its duration over the time-optimal one (s); None: S-curve
    min_jerk_extra_s: float | None = None

    def __post_init__(self) -> None:
        if not (self.v_max > 0.0 and self.a_max > 0.0 and 0.0 < self.lateral_frac < 1.0):
            raise ValueError("need v_max > 0, a_max > 0 and 0 < lateral_frac < 1")
        if not self.jerk_time_s >= 0.0:
            raise ValueError("jerk_time_s must be >= 0")
        if self.min_jerk_extra_s is not None and not self.min_jerk_extra_s >= 0.0:
            raise ValueError("min_jerk_extra_s must be >= 0 (or None)")
        for vz in (self.vz_up_max, self.vz_down_max):
            if vz is not None and not vz > 0.0:
                raise ValueError("vz_up_max and vz_down_max must be positive (or None)")

    def time_scaled(self, k: float) -> TrajectoryLimits:
        """The limits whose time law is this one's slowed by ``k`` >= 1: speeds / k,
        acceleration / k^2, the jerk window and the minimum-jerk law's extra time * k. Every
        rest-to-rest trajectory over a path then takes k times as long, passes the same
        points at k times the time, and has its jerk divided by k^3."""
        if not k >= 1.0:
            raise ValueError("time scaling must be >= 1")
        if k == 1.0:
            return self

        def slower(v: float | None) -> float | None:
            return None if v is None else v / k

        return dataclasses.replace(
            self,
            v_max=self.v_max / k,
            a_max=self.a_max / k**2,
            vz_up_max=slower(self.vz_up_max),
            vz_down_max=slower(self.vz_down_max),
            jerk_time_s=self.jerk_time_s * k,
            min_jerk_extra_s=None if self.min_jerk_extra_s is None else self.min_jerk_extra_s * k,
        )

    def flight_time(self, distance: float, min_jerk: bool | None = None) -> float:
        """How long a trajectory from rest takes over a level straight line of ``distance``
        m (within 0.15 % of :func:`time_parameterise`'s): the time-optimal time plus the
        S-curve's jerk window, or the minimum-jerk law's duration, the time-optimal time
        plus ``min_jerk_extra_s``, longer where its peak speed ``1.875 d / T`` or
        acceleration ``5.77 d / T^2`` would be above the limits. ``min_jerk``: that law's
        (True; ``min_jerk_extra_s`` None counts as 0) or the S-curve's (False); None: the
        one these limits fly the line with (the S-curve beyond
        :data:`MIN_JERK_MAX_STRETCH`)."""
        t_opt = rest_to_rest_time(distance, self)
        if min_jerk is False or (min_jerk is None and self.min_jerk_extra_s is None):
            return t_opt + self.jerk_time_s
        d = max(float(distance), 0.0)
        wanted = t_opt + (self.min_jerk_extra_s or 0.0)
        fit = max(wanted, _MJ_PEAK_SPEED * d / self.v_max,
                  math.sqrt(_MJ_PEAK_ACCEL * d / self.a_max))
        if min_jerk is None and fit > wanted * MIN_JERK_MAX_STRETCH:
            return t_opt + self.jerk_time_s
        return fit


DEFAULT_TRAJECTORY_LIMITS = TrajectoryLimits()


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A time-parameterised path; sample it with :meth:`sample`."""

    times: np.ndarray  # (K,) time at each knot, times[0] = 0
    arc: np.ndarray  # (K,) path parameter (chord length) at each knot
    speed: np.ndarray  # (K,) speed along the path at each knot
    tangential: np.ndarray  # (K-1,) constant tangential acceleration per segment
    curve: PathCurve | None  # p(s); None for a stationary trajectory
    start: np.ndarray  # (3,)
    end: np.ndarray  # (3,)
    window: float = 0.0  # jerk limit: moving-average window W of the time law (s)
    shift: float = 0.0  # the window's shift sigma (s), 0 <= sigma <= W / 2
    min_jerk_s: float = 0.0  # > 0: the minimum-jerk law of this duration (module docstring)

    @property
    def duration(self) -> float:
        if self.min_jerk_s > 0.0:
            return self.min_jerk_s
        return float(self.times[-1]) + self.window - self.shift

    @property
    def start_speed(self) -> float:
        return float(self.speed[0])

    @property
    def length(self) -> float:
        return float(self.arc[-1])

    def stretched(self, duration: float) -> Trajectory:
        """The same path flown slower, to take ``duration`` (>= this one's): time scaled by
        ``k = duration / self.duration``, so at ``t`` it is where this one is at ``t / k``,
        with the speed / k, the acceleration / k^2 and the jerk / k^3 (the jerk window
        grows k times). The start speed is divided by k too: stretch a trajectory that
        starts at rest, or slowly enough for that step (``pso_strategy.stretchable``).
        Shorter ``duration``: this one unchanged (limits are not raised)."""
        k = duration / self.duration if self.duration > 0.0 else 1.0
        if self.curve is None or not k > 1.0:
            return self
        return dataclasses.replace(
            self, times=self.times * k, speed=self.speed / k,
            tangential=self.tangential / (k * k), window=self.window * k, shift=self.shift * k,
            min_jerk_s=self.min_jerk_s * k,
        )

    def _law(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The (unsmoothed) profile at ``t``: arc s, speed v, tangential acceleration a and
        the integral of s from 0; before 0 at ``v_start`` backwards, after the end at rest."""
        end = float(self.times[-1])
        tc = np.clip(t, 0.0, end)
        k = np.clip(np.searchsorted(self.times, tc, side="right") - 1, 0, self.times.size - 2)
        tau = tc - self.times[k]
        a = self.tangential[k]
        v0 = self.speed[k]
        dt = np.diff(self.times)
        seg = self.arc[:-1] * dt + self.speed[:-1] * dt**2 / 2 + self.tangential * dt**3 / 6
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s = self.arc[k] + v0 * tau + 0.5 * a * tau * tau
        integral = cum[k] + self.arc[k] * tau + v0 * tau**2 / 2 + a * tau**3 / 6
        v = v0 + a * tau
        before, after = t < 0.0, t >= end
        vs = float(self.speed[0])
        s = np.where(before, vs * t, np.where(after, self.length, s))
        v = np.where(before, vs, np.where(after, 0.0, v))
        a = np.where(before | after, 0.0, a)
        integral = np.where(before, 0.5 * vs * t * t,
                            np.where(after, cum[-1] + self.length * (t - end), integral))
        return s, v, a, integral
    def sample(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at time(s) ``t`` (scalar -> (3,), (T,) -> (T, 3))."""
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        t_arr = np.atleast_1d(t_arr)
        if self.curve is None:
            pos = np.broadcast_to(self.start, (t_arr.size, 3)).copy()
            zero = np.zeros((t_arr.size, 3))
            out = (pos, zero, zero.copy())
        else:
            ended = t_arr >= self.duration
            if self.min_jerk_s > 0.0:
                s, v, a = _min_jerk(t_arr, self.min_jerk_s, self.length, self.start_speed)
            elif self.window > 0.0:
                w = self.window
                hi = np.maximum(t_arr, 0.0) + self.shift
                s1, v1, _, i1 = self._law(hi)
                s0, v0, _, i0 = self._law(hi - w)
                s = np.minimum((i1 - i0) / w, self.length)  # < 0 (cm) is extrapolated
                v = (s1 - s0) / w
                a = (v1 - v0) / w
                before = t_arr < 0.0
                v = np.where(before, self.speed[0], v)
                a = np.where(before, 0.0, a)
            else:
                tc = np.clip(t_arr, 0.0, self.duration)
                s, v, a, _ = self._law(tc)
                s = np.clip(s, 0.0, self.length)
                a = np.where(t_arr < 0.0, 0.0, a)
            v = np.where(ended, 0.0, v)
            a = np.where(ended, 0.0, a)
            d1 = self.curve(s, 1)
            d2 = self.curve(s, 2)
            pos = self.curve(s)
            vel = d1 * v[:, None]
            acc = d2 * (v * v)[:, None] + d1 * a[:, None]
            pos[ended] = self.end
            out = (pos, vel, acc)
        if scalar:
            return out[0][0], out[1][0], out[2][0]
        return out


def _min_jerk(
    t: np.ndarray, duration: float, length: float, v_start: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc length, speed and tangential acceleration of the minimum-jerk law at ``t``
    (module docstring); after the end at rest."""
    u = np.clip(t / duration, 0.0, 1.0)
    q = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
    q1 = 30.0 * u * u * (1.0 - u) ** 2
    q2 = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    h = u * (1.0 - u) ** 3 * (1.0 + 3.0 * u)
    h1 = (1.0 - u) ** 2 * (1.0 + 2.0 * u - 15.0 * u * u)
    h2 = 12.0 * u * (1.0 - u) * (5.0 * u - 3.0)
    vt = v_start * duration
    s = length * q + vt * h
    v = (length * q1 + vt * h1) / duration
    a = (length * q2 + vt * h2) / (duration * duration)
    return s, v, a  # before 0: at the start with v_start (u clipped), as the S-curve


_MJ_CHECK = np.linspace(0.0, 1.0, 201)  # where the minimum-jerk law is checked (of T)
_MJ_GROW = 1.05  # ... how much longer it is made each time it breaks a limit
_MJ_BISECT = 5  # ... and then the last step is halved this often (to 0.15 %)
_MJ_PEAK_SPEED = 1.875  # the quintic's peak speed, x L / T
_MJ_PEAK_ACCEL = 10.0 / math.sqrt(3.0)  # ... and peak acceleration, x L / T^2
# A bend mid-path caps the quintic's speed where it peaks, and slows the whole flight (30
# Fig. 6 detours: 1.25-1.9 x the time-optimal flight plus the extra time): beyond this, the
# S-curve, which slows at the bend alone, is flown
MIN_JERK_MAX_STRETCH = 1.1


def _min_jerk_fits(
    duration: float, length: float, v_start: float, arc: np.ndarray, v2_lim: np.ndarray,
    kappa: np.ndarray, a_max: float,
) -> bool | None:
    """Whether the minimum-jerk law of ``duration`` keeps within the speed limits ``v2_lim``
    (squared, at ``arc``) and the friction circle; None where it backs up or overshoots the
    end (a longer one would only do more of that)."""
    s, v, a = _min_jerk(_MJ_CHECK * duration, duration, length, v_start)
    if float(v.min()) < -1e-9 or float(s.max()) > length * (1.0 + 1e-9):
        return None
    v2 = v * v
    kap = np.interp(s, arc, kappa)
    return bool(np.all(v2 <= np.interp(s, arc, v2_lim) * (1.0 + 1e-9))
                and np.all(a * a + (kap * v2) ** 2 <= a_max * a_max * (1.0 + 1e-9)))


def _min_jerk_duration(
    duration: float, longest: float, length: float, v_start: float, arc: np.ndarray,
    v2_lim: np.ndarray, kappa: np.ndarray, a_max: float,
) -> float | None:
    """``duration``, or the shortest longer one up to ``longest`` (to 0.15 %) with which the
    minimum-jerk law keeps within the limits (:func:`_min_jerk_fits`); None if there is
    none."""
    def fits(d: float) -> bool | None:
        return _min_jerk_fits(d, length, v_start, arc, v2_lim, kappa, a_max)

    ok = fits(duration)
    if ok:
        return duration
    while duration < longest:
        if ok is None:
            return None
        short, duration = duration, min(duration * _MJ_GROW, longest)
        ok = fits(duration)
        if ok:
            for _ in range(_MJ_BISECT):
                mid = 0.5 * (short + duration)
                if fits(mid):
                    duration = mid
                else:
                    short = mid
            return duration
    return None


def _stationary(point: np.ndarray) -> Trajectory:
    z = np.zeros(1)
    return Trajectory(times=z, arc=z, speed=z, tangential=np.zeros(0), curve=None,
                      start=point.copy(), end=point.copy())


def time_parameterise(
    points: np.ndarray,
    limits: TrajectoryLimits = DEFAULT_TRAJECTORY_LIMITS,
    v_start: float = 0.0,
    n_knots: int = 101,
) -> Trajectory:
    """Time-parameterise a sampled path ``points`` (M, 3), ending at rest.

    The speed profile is computed on ``max(n_knots, M)`` knots evenly spaced
    along the path. ``v_start`` (m/s) is the initial speed along the path.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if pts.shape[0] == 0:
        raise ValueError("cannot time-parameterise an empty path")
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    keep = np.concatenate([[True], step > _MIN_STEP])
    pts = pts[keep]
    if pts.shape[0] < 2:
        return _stationary(pts[0])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    curve = PathCurve.fit(arc, pts)
    # the speed profile lives on knots evenly spaced along the path
    arc = np.linspace(0.0, arc[-1], max(n_knots, pts.shape[0]))
    # Curvature on a 4x finer grid, so a short bend between two knots is not missed; each
    # knot takes the largest curvature within one knot spacing of it.
    sub = 4
    fine = np.linspace(0.0, arc[-1], sub * (arc.size - 1) + 1)
    d1 = curve(fine, 1)
    d2 = curve(fine, 2)
    n1 = np.linalg.norm(d1, axis=1)
    kappa_fine = np.linalg.norm(np.cross(d1, d2), axis=1) / np.maximum(n1, 1e-12) ** 3
    padded = np.pad(kappa_fine, sub, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * sub + 1)[::sub]
    kappa_node = windows.max(axis=1)
    kappa_seg = np.maximum(kappa_node[1:], kappa_node[:-1])  # the sharper end of a segment
    a_max, v_max = limits.a_max, limits.v_max
    lat = limits.lateral_frac * a_max
    v2_lim = np.minimum(v_max * v_max, lat / np.maximum(kappa_node, 1e-12))
    # climb / descent rate: speed * (the steepest tangent within one knot spacing)
    tz = d1[:, 2] / np.maximum(n1, 1e-12)
    for vz, sign in ((limits.vz_up_max, 1.0), (limits.vz_down_max, -1.0)):
        if vz is None:
            continue
        steep = np.lib.stride_tricks.sliding_window_view(
            np.pad(np.maximum(sign * tz, 0.0), sub, mode="edge"), 2 * sub + 1
        )[::sub].max(axis=1)
        v2_lim = np.minimum(v2_lim, (vz / np.maximum(steep, 1e-12)) ** 2)
    ds = np.diff(arc)

    # forward / backward passes on plain floats (K ~ 100: faster than numpy here)
    v2l, ksg, dsl = v2_lim.tolist(), kappa_seg.tolist(), ds.tolist()
    a2 = a_max * a_max
    k_n = len(v2l)
    v2 = [0.0] * k_n
    v2[0] = min(max(v_start, 0.0) ** 2, v2l[0])
    for k in range(1, k_n):
        hi = max(min(v2l[k], v2[k - 1] + 2.0 * a_max * dsl[k - 1]), v2[k - 1])
        a_t = math.sqrt(max(a2 - (ksg[k - 1] * hi) ** 2, 0.0))
        v2[k] = min(v2l[k], v2[k - 1] + 2.0 * a_t * dsl[k - 1])
    v2[-1] = 0.0
    for k in range(k_n - 2, -1, -1):
        hi = max(v2[k + 1], min(v2[k], v2[k + 1] + 2.0 * a_max * dsl[k]))
        a_t = math.sqrt(max(a2 - (ksg[k] * hi) ** 2, 0.0))
        v2[k] = min(v2[k], v2[k + 1] + 2.0 * a_t * dsl[k])
    v2a = np.array(v2)
    speed = np.sqrt(v2a)
    tangential = (v2a[1:] - v2a[:-1]) / (2.0 * ds)
    dt = 2.0 * ds / np.maximum(speed[1:] + speed[:-1], 1e-12)
    times = np.concatenate([[0.0], np.cumsum(dt)])
    if limits.min_jerk_extra_s is not None:
        wanted = float(times[-1]) + limits.min_jerk_extra_s
        mj = _min_jerk_duration(wanted, wanted * MIN_JERK_MAX_STRETCH, float(arc[-1]),
                                float(speed[0]), arc, v2_lim, kappa_node, a_max)
        if mj is not None:
            return Trajectory(times=times, arc=arc, speed=speed, tangential=tangential,
                              curve=curve, start=curve(0.0), end=pts[-1].copy(), min_jerk_s=mj)
    window = float(limits.jerk_time_s)
    shift = 0.5 * window * min(1.0, float(speed[0]) / _SHIFT_FULL_SPEED)
    return Trajectory(times=times, arc=arc, speed=speed, tangential=tangential, curve=curve,
                      start=curve(0.0), end=pts[-1].copy(), window=window, shift=shift)


def rest_to_rest_time(
    distance: float, limits: TrajectoryLimits = DEFAULT_TRAJECTORY_LIMITS
) -> float:
    """The minimum time (s) to travel ``distance`` (m) in a straight line from rest to rest:
    ``2 sqrt(d / a_max)`` when ``v_max`` is never reached, else ``d / v_max + v_max / a_max``."""
    d = max(float(distance), 0.0)
    v, a = limits.v_max, limits.a_max
    return 2.0 * math.sqrt(d / a) if d <= v * v / a else d / v + v / a
