"""The paper's cascade PI position controller (section 2.4, eq. 14-16) and attitude mapping.

Per axis, with ``x = p - p_ref`` (position error) and ``v = v - v_ref``:

    e = Kpx x + v                       (eq. 14)
    a = a_ff - Kpv e - Kiv integral(e)  (eq. 15, an acceleration in ENU)

which expands to eq. 16. For a double integrator the closed loop is
``s^3 + Kpv s^2 + (Kpx Kpv + Kiv) s + Kpx Kiv`` (stable by Routh: Kpv (Kpx Kpv +
Kiv) > Kpx Kiv).

Gains (tuned on the emulated PX4 quad, vehicle_emulator.VehicleModel: SIH 1 kg,
linear drag 1 N s/m, PX4 attitude P MC_ROLL_P 4 and rate loops): an attitude
set-point becomes acceleration with an effective lag of 0.24 s (area above the
step response; bandwidth ~4 rad/s), which bounds the outer loops. The attitude
feed-forward adds drag at the *reference* velocity, so the vehicle's own drag
acts on the velocity error: the velocity loop's crossover is Kpv + 1 = 2.5 rad/s,
phase margin ~60 deg against the 0.24 s lag. Kpx = 0.6 1/s keeps the position
loop a factor 4 below it (PD part ``s^2 + 2.5 s + 0.9``: overdamped, no
overshoot from the feedback); Kiv = 0.1 1/s^2 only trims what the model misses
(hover thrust, a few %). A grid over Kpx 0.4-2, Kpv 1-4, Kiv 0-0.4 on a
single-vehicle harness (6 m at 5 m/s^2 and three 3-D moves) picked these: the old
1.0 / 2.0 / 0.4 overshot each vertex by 0.3-0.4 m and flew 12 % long; these 0.03 m
and 1.4 %. Step of 2 m on the vehicle model: 1.7 % overshoot, within 0.1 m after
5.7 s (tests/gcs/hunt/test_cascade_pi.py). The trajectory's acceleration is the
feed-forward; HuntController delays the reference by the attitude lag.

Limits (in acceleration space, so anti-windup sees them): the thrust vector
``f = a + g e_z`` keeps its vertical part in the range allowed by
``[thr_min, thr_max]`` first, then its horizontal part is cut to the tilt
limit and to the remaining thrust. Anti-windup: the integral is clamped so
``Kiv |integral| <= i_max_accel`` per axis, and an axis does not integrate in
a step where its command is saturated (conditional integration).

Attitude: :func:`enu_accel_to_attitude_ned` maps the ENU acceleration to the
body attitude whose thrust axis (-z of FRD) lies along ``f``, with the wanted
heading, as a quaternion (w, x, y, z) rotating FRD body vectors into NED, the
convention of MAVLink SET_ATTITUDE_TARGET / PX4, plus collective thrust
``|f| * hover_thrust / g`` in [thr_min, thr_max].

State (the integral) is passed in and returned; everything is vectorised over
N vehicles (arrays (N, 3)); a single vehicle may pass (3,) arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protocol.constants import STANDARD_GRAVITY
from protocol.frames import (
    enu_to_ned_array,
    ned_to_enu_array,
    quat_from_euler_array,
    quat_rotate_array,
    yaw_enu_to_ned_array,
)


@dataclass(frozen=True)
class PIGains:
    """Cascade PI gains (same on every axis): Kpx 1/s, Kpv 1/s, Kiv 1/s^2."""

    kpx: float = 0.6
    kpv: float = 1.5
    kiv: float = 0.1


DEFAULT_GAINS = PIGains()


@dataclass(frozen=True)
class ThrustLimits:
    """Vehicle limits for the thrust-vector mapping (the emulated 1 kg quad: PX4 defaults)."""

    hover_thrust: float = 0.49  # SIH: m g / (4 T_max) = 9.81 / 20
    thr_min: float = 0.12  # MPC_THR_MIN
    thr_max: float = 0.9  # below 1: the mixer keeps roll/pitch authority
    tilt_max: float = float(np.deg2rad(45.0))  # rad from vertical, MPC_TILTMAX_AIR
    i_max_accel: float = 2.0  # m/s^2, authority of the integral term per axis
    gravity: float = STANDARD_GRAVITY

    def __post_init__(self) -> None:
        if not 0.0 < self.thr_min < self.hover_thrust < self.thr_max <= 1.0:
            raise ValueError("need 0 < thr_min < hover_thrust < thr_max <= 1")
        if not 0.0 < self.tilt_max < np.pi / 2:
            raise ValueError("tilt_max must lie in (0, pi/2)")

    @property
    def f_min(self) -> float:
        """Smallest specific thrust (m/s^2)."""
        return self.gravity * self.thr_min / self.hover_thrust

    @property
    def f_max(self) -> float:
        """Largest specific thrust (m/s^2)."""
        return self.gravity * self.thr_max / self.hover_thrust


DEFAULT_LIMITS = ThrustLimits()


@dataclass(frozen=True, eq=False)
class PIState:
    """Integral of ``e`` per vehicle and axis, (N, 3) in metres."""

    integral: np.ndarray

    @staticmethod
    def zeros(n: int | None = None) -> PIState:
        """Zero state for ``n`` vehicles ((3,) if ``n`` is None)."""
        return PIState(np.zeros(3) if n is None else np.zeros((n, 3)))


@dataclass(frozen=True, eq=False)
class AttitudeTarget:
    """Attitude set-point: quaternion (w, x, y, z) FRD->NED, thrust in [0, 1], Euler (rad).

    ``roll``, ``pitch``, ``yaw`` are the NED/FRD ZYX Euler angles of ``q``
    (yaw from north, clockwise). ``accel`` is the ENU acceleration the set-point
    produces (after limits). Leading shape (N,) or scalar.
    """

    q: np.ndarray
    thrust: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    accel: np.ndarray


def limit_accel(
    accel_enu: np.ndarray,
    limits: ThrustLimits = DEFAULT_LIMITS,
) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration (..., 3) achievable within thrust and tilt limits, and per-axis saturation.

    Vertical priority: ``f_z = a_z + g`` clamped to ``[f_min, f_max]``, then
    ``|f_xy| <= min(f_z tan(tilt_max), sqrt(f_max^2 - f_z^2))``. Returns the
    limited ENU acceleration and a bool array (..., 3), True where an axis was cut.
    """
    a = np.asarray(accel_enu, dtype=float)
    g = limits.gravity
    fz = a[..., 2] + g
    fz_l = np.clip(fz, limits.f_min, limits.f_max)
    sat_z = fz_l != fz
    fxy = a[..., :2]
    nxy = np.sqrt(np.sum(fxy * fxy, axis=-1))
    cap = np.minimum(fz_l * np.tan(limits.tilt_max),
                     np.sqrt(np.maximum(limits.f_max ** 2 - fz_l ** 2, 0.0)))
    sat_xy = nxy > cap
    scale = np.where(sat_xy, cap / np.maximum(nxy, 1e-12), 1.0)
    out = np.empty_like(a)
    out[..., :2] = fxy * scale[..., None]
    out[..., 2] = fz_l - g
    sat = np.stack([sat_xy, sat_xy, sat_z], axis=-1)
    return out, sat


def cascade_pi(
    state: PIState,
    position: np.ndarray,
    velocity: np.ndarray,
    position_ref: np.ndarray,
    velocity_ref: np.ndarray,
    accel_ff: np.ndarray,
    dt: float,
    gains: PIGains = DEFAULT_GAINS,
    limits: ThrustLimits = DEFAULT_LIMITS,
) -> tuple[np.ndarray, PIState]:
    """One controller step: limited ENU acceleration command (..., 3) and the new state."""
    if dt <= 0.0:
        raise ValueError(f"dt must be positive, got {dt!r}")
    x = np.asarray(position, dtype=float) - np.asarray(position_ref, dtype=float)
    v = np.asarray(velocity, dtype=float) - np.asarray(velocity_ref, dtype=float)
    e = gains.kpx * x + v
    i_old = np.asarray(state.integral, dtype=float)
    i_lim = limits.i_max_accel / gains.kiv if gains.kiv > 0.0 else 0.0
    i_new = np.clip(i_old + e * dt, -i_lim, i_lim)
    ff = np.asarray(accel_ff, dtype=float)
    a_new, sat = limit_accel(ff - gains.kpv * e - gains.kiv * i_new, limits)
    # conditional integration: a saturated axis keeps its old integral
    i_next = np.where(sat, np.clip(i_old, -i_lim, i_lim), i_new)
    if np.any(sat):
        a_new, _ = limit_accel(ff - gains.kpv * e - gains.kiv * i_next, limits)
    return a_new, PIState(i_next)


def enu_accel_to_attitude_ned(
    accel_enu: np.ndarray,
    yaw_enu: np.ndarray | float,
    limits: ThrustLimits = DEFAULT_LIMITS,
) -> AttitudeTarget:
    """Map a commanded ENU acceleration and ENU yaw to a NED/FRD attitude set-point.

    Frames (formulas from :mod:`protocol.frames`): ENU world (x east, y north,
    z up) to NED world (x north, y east, z down) by ``(n, e, d) = (y, x, -z)``;
    ENU yaw ``psi`` to NED yaw ``pi/2 - psi``. The specific thrust
    ``f = a + g e_z`` (ENU, limited by :func:`limit_accel`) points along the
    body's -z (FRD), i.e. body z in NED is ``-f_ned / |f|``; body x is the
    heading direction projected perpendicular to body z (PX4's
    bodyz-to-attitude). The quaternion rotates body FRD vectors into NED, as
    SET_ATTITUDE_TARGET expects, with w >= 0; it is built from the ZYX Euler
    angles of that body frame (no gimbal lock: the tilt stays below
    ``tilt_max`` < 90 deg). Collective
    thrust is ``|f| * hover_thrust / g`` clamped to ``[thr_min, thr_max]``.
    """
    a_lim, _ = limit_accel(accel_enu, limits)
    f_enu = a_lim + np.array([0.0, 0.0, limits.gravity])
    f_ned = enu_to_ned_array(f_enu)
    f_norm = np.linalg.norm(f_ned, axis=-1)
    z_b = -f_ned / f_norm[..., None]
    psi = np.broadcast_to(yaw_enu_to_ned_array(yaw_enu), f_norm.shape)
    y_c = np.stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)], axis=-1)
    x_b = np.cross(y_c, z_b)
    x_b /= np.linalg.norm(x_b, axis=-1, keepdims=True)
    y_b = np.cross(z_b, x_b)
    rot = np.stack([x_b, y_b, z_b], axis=-1)  # columns: body axes in NED
    thrust = np.clip(f_norm * limits.hover_thrust / limits.gravity, limits.thr_min,
                     limits.thr_max)
    roll = np.arctan2(rot[..., 2, 1], rot[..., 2, 2])
    pitch = np.arcsin(np.clip(-rot[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(rot[..., 1, 0], rot[..., 0, 0])
    q = quat_from_euler_array(roll, pitch, yaw)
    q = np.where(q[..., :1] < 0.0, -q, q)
    return AttitudeTarget(q=q, thrust=thrust, roll=roll, pitch=pitch, yaw=yaw, accel=a_lim)


def quat_to_thrust_axis_enu(q: np.ndarray) -> np.ndarray:
    """The body thrust axis (FRD -z) in ENU for quaternions (..., 4) (w, x, y, z) FRD->NED."""
    return ned_to_enu_array(quat_rotate_array(q, np.array([0.0, 0.0, -1.0])))


def position_control(
    state: PIState,
    position: np.ndarray,
    velocity: np.ndarray,
    position_ref: np.ndarray,
    velocity_ref: np.ndarray,
    accel_ff: np.ndarray,
    yaw_enu: np.ndarray | float,
    dt: float,
    gains: PIGains = DEFAULT_GAINS,
    limits: ThrustLimits = DEFAULT_LIMITS,
) -> tuple[AttitudeTarget, PIState]:
    """:func:`cascade_pi` then :func:`enu_accel_to_attitude_ned`."""
    accel, new_state = cascade_pi(state, position, velocity, position_ref, velocity_ref,
                                  accel_ff, dt, gains, limits)
    return enu_accel_to_attitude_ned(accel, yaw_enu, limits), new_state
