"""PX4-like multicopter control cascade, pure and stepped with explicit dt.

position P -> velocity PID -> acceleration -> thrust vector and attitude
-> quaternion attitude P -> body-rate PID -> mixer -> motor commands.
Follows PX4's PositionControl, AttitudeControl, RateControl and the
multirotor control allocation (normalised pseudo-inverse, airmode off).
Everything is in the vehicle's local NED frame, body FRD.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from protocol.constants import STANDARD_GRAVITY as GRAVITY

from .params import ParamStore
from .rotation import (
    Quat,
    Vec3,
    clamp,
    cross,
    norm,
    normalized,
    q_canonical,
    q_conj,
    q_from_dcm_columns,
    q_from_two_vectors,
    q_mul,
    q_rotate,
)

NAN = math.nan


def _finite(v: float) -> bool:
    return v == v and v not in (math.inf, -math.inf)


def land_descent_speed(height: float, p: ParamStore) -> float:
    """Auto-land descent speed at ``height`` m above home, as PX4's FlightTaskAuto:
    MPC_Z_V_AUTO_DN above MPC_LAND_ALT1, MPC_LAND_SPEED below MPC_LAND_ALT2, linear in
    between (math::gradual). Without a distance sensor PX4 measures height above home."""
    low, high = p["MPC_LAND_ALT2"], p["MPC_LAND_ALT1"]
    slow, fast = p["MPC_LAND_SPEED"], p["MPC_Z_V_AUTO_DN"]
    if height <= low:
        return slow
    if height >= high:
        return fast
    return slow + (fast - slow) * (height - low) / (high - low)


@dataclass(frozen=True)
class TrajectorySetpoint:
    """PX4 trajectory_setpoint: NaN components are not controlled."""

    position: Vec3 = (NAN, NAN, NAN)
    velocity: Vec3 = (NAN, NAN, NAN)
    acceleration: Vec3 = (NAN, NAN, NAN)
    yaw: float = NAN
    yawspeed: float = NAN


@dataclass(frozen=True)
class AttitudeSetpoint:
    """PX4 vehicle_attitude_setpoint: attitude quaternion (FRD in NED) and collective thrust."""

    attitude: Quat
    thrust: float  # collective, 0..1 (body -z)
    yawspeed: float = NAN


@dataclass(frozen=True)
class RatesSetpoint:
    """PX4 vehicle_rates_setpoint: body rates (rad/s) and collective thrust."""

    rates: Vec3  # body, rad/s
    thrust: float


def _limit_tilt(body_z: Vec3, max_tilt: float) -> Vec3:
    """Rotate unit body_z towards e_z so its angle to it is at most max_tilt."""
    cos_tilt = clamp(body_z[2], -1.0, 1.0)
    angle = math.acos(cos_tilt)
    if angle <= max_tilt:
        return body_z
    horiz = math.hypot(body_z[0], body_z[1])
    if horiz < 1e-9:
        return (0.0, 0.0, 1.0)
    s = math.sin(max_tilt) / horiz
    return (body_z[0] * s, body_z[1] * s, math.cos(max_tilt))


def thrust_to_attitude(thrust_ned: Vec3, yaw: float) -> AttitudeSetpoint:
    """PX4 bodyzToAttitude: attitude whose body -z points along thrust, with yaw."""
    body_z = normalized((-thrust_ned[0], -thrust_ned[1], -thrust_ned[2]))
    if norm(body_z) < 0.5:
        body_z = (0.0, 0.0, 1.0)
    y_c = (-math.sin(yaw), math.cos(yaw), 0.0)
    body_x = cross(y_c, body_z)
    if body_z[2] < 0.0:
        body_x = (-body_x[0], -body_x[1], -body_x[2])
    if abs(body_z[2]) < 1e-6:
        body_x = (0.0, 0.0, 1.0)
    body_x = normalized(body_x)
    body_y = cross(body_z, body_x)
    return AttitudeSetpoint(q_from_dcm_columns(body_x, body_y, body_z), norm(thrust_ned))


class PositionController:
    """PX4 PositionControl: position P, velocity PID with anti-windup, thrust."""

    def __init__(self, params: ParamStore) -> None:
        self.params = params
        self.vel_int: list[float] = [0.0, 0.0, 0.0]

    def reset(self) -> None:
        self.vel_int = [0.0, 0.0, 0.0]

    def update(
        self,
        dt: float,
        position: Vec3,
        velocity: Vec3,
        vel_dot: Vec3,
        sp: TrajectorySetpoint,
        cruise_limit: bool = False,
    ) -> Vec3:
        """Thrust vector setpoint (NED, normalised collective units)."""
        P = self.params
        kp = (P["MPC_XY_P"], P["MPC_XY_P"], P["MPC_Z_P"])
        # Position P -> velocity setpoint, feed-forward added where given.
        vel_pos = [NAN, NAN, NAN]
        for i in range(3):
            if _finite(sp.position[i]):
                vel_pos[i] = (sp.position[i] - position[i]) * kp[i]
        vel_sp = [0.0, 0.0, 0.0]
        ff = [0.0, 0.0, 0.0]
        for i in range(3):
            has_pos, has_vel = _finite(vel_pos[i]), _finite(sp.velocity[i])
            ff[i] = sp.velocity[i] if has_vel else 0.0
            vel_sp[i] = (vel_pos[i] if has_pos else 0.0) + ff[i]
            if not has_pos and not has_vel and not _finite(sp.acceleration[i]):
                vel_sp[i] = 0.0  # nothing commanded on this axis: hold still
        # Horizontal limit, feed-forward first (PX4 constrainXY).
        v_max = P["MPC_XY_CRUISE"] if cruise_limit else P["MPC_XY_VEL_MAX"]
        vel_sp[0], vel_sp[1] = _constrain_xy(
            (vel_sp[0] - ff[0], vel_sp[1] - ff[1]), (ff[0], ff[1]), v_max
        )
        vel_sp[2] = clamp(vel_sp[2], -P["MPC_Z_VEL_MAX_UP"], P["MPC_Z_VEL_MAX_DN"])

        # Velocity PID -> acceleration setpoint.
        kvp = (P["MPC_XY_VEL_P_ACC"], P["MPC_XY_VEL_P_ACC"], P["MPC_Z_VEL_P_ACC"])
        kvi = (P["MPC_XY_VEL_I_ACC"], P["MPC_XY_VEL_I_ACC"], P["MPC_Z_VEL_I_ACC"])
        kvd = (P["MPC_XY_VEL_D_ACC"], P["MPC_XY_VEL_D_ACC"], P["MPC_Z_VEL_D_ACC"])
        vel_err = [vel_sp[i] - velocity[i] for i in range(3)]
        vd = list(vel_dot)
        for i in range(3):
            if not _finite(sp.position[i]) and not _finite(sp.velocity[i]):
                if _finite(sp.acceleration[i]):
                    # Acceleration only (Altitude mode, Descend without an estimate):
                    # PX4's velocity PID contributes nothing on this axis.
                    vel_err[i] = 0.0
                    self.vel_int[i] = 0.0
                    vd[i] = 0.0
        acc_sp = [0.0, 0.0, 0.0]
        for i in range(3):
            a = vel_err[i] * kvp[i] + self.vel_int[i] - vd[i] * kvd[i]
            if _finite(sp.acceleration[i]):
                a += sp.acceleration[i]
            acc_sp[i] = a

        hover = P["MPC_THR_HOVER"]
        thr_min, thr_max = P["MPC_THR_MIN"], P["MPC_THR_MAX"]
        thr = _acceleration_to_thrust(acc_sp, hover, thr_min, math.radians(P["MPC_TILTMAX_AIR"]))

        # Vertical anti-windup: stop integrating into a saturated thrust.
        if (thr[2] >= -thr_min and vel_err[2] >= 0.0) or (thr[2] <= -thr_max and vel_err[2] <= 0.0):
            vel_err[2] = 0.0
        # Vertical priority with a horizontal margin (MPC_THR_XY_MARG 0.3).
        txy = math.hypot(thr[0], thr[1])
        alloc_xy = min(txy, 0.3)
        tz = max(thr[2], -math.sqrt(max(thr_max * thr_max - alloc_xy * alloc_xy, 0.0)))
        txy_max = math.sqrt(max(thr_max * thr_max - tz * tz, 0.0))
        tx, ty = thr[0], thr[1]
        if txy > txy_max and txy > 0.0:
            tx, ty = tx / txy * txy_max, ty / txy * txy_max
        # Horizontal tracking anti-windup.
        produced = (tx * GRAVITY / hover, ty * GRAVITY / hover)
        if acc_sp[0] ** 2 + acc_sp[1] ** 2 > produced[0] ** 2 + produced[1] ** 2:
            lim = produced
        else:
            lim = (acc_sp[0], acc_sp[1])
        arw = 2.0 / kvp[0] if kvp[0] > 0 else 0.0
        vel_err[0] -= arw * (acc_sp[0] - lim[0])
        vel_err[1] -= arw * (acc_sp[1] - lim[1])
        for i in range(3):
            self.vel_int[i] += vel_err[i] * kvi[i] * dt
        # Keep the vertical integrator within what thrust can express.
        self.vel_int[2] = clamp(self.vel_int[2], -GRAVITY, GRAVITY)
        return (tx, ty, tz)


def _constrain_xy(v0: tuple[float, float], v1: tuple[float, float], vmax: float):
    """PX4 ControlMath::constrainXY: |v0 + v1| <= vmax, keeping v1 as far as possible."""
    sx, sy = v0[0] + v1[0], v0[1] + v1[1]
    if math.hypot(sx, sy) <= vmax:
        return sx, sy
    n1 = math.hypot(v1[0], v1[1])
    if n1 >= vmax:
        return v1[0] / n1 * vmax, v1[1] / n1 * vmax
    n0 = math.hypot(v0[0], v0[1])
    if n0 < 1e-9:
        return v1
    # Largest s in [0, 1] with |s v0 + v1| = vmax.
    u = (v0[0] / n0, v0[1] / n0)
    m = u[0] * v1[0] + u[1] * v1[1]
    c = n1 * n1 - vmax * vmax
    s = -m + math.sqrt(max(m * m - c, 0.0))
    return v1[0] + u[0] * s, v1[1] + u[1] * s


def _acceleration_to_thrust(acc: list[float], hover: float, thr_min: float, tilt_max: float):
    body_z = normalized((-acc[0], -acc[1], GRAVITY))
    body_z = _limit_tilt(body_z, tilt_max)
    thrust_ned_z = acc[2] * (hover / GRAVITY) - hover
    cos_tilt = body_z[2]
    collective = min(thrust_ned_z / cos_tilt, -thr_min)
    return (body_z[0] * collective, body_z[1] * collective, body_z[2] * collective)


class AttitudeController:
    """PX4 AttitudeControl: quaternion P with reduced-attitude yaw weighting."""

    def __init__(self, params: ParamStore) -> None:
        self.params = params

    def update(self, q: Quat, sp: AttitudeSetpoint) -> Vec3:
        P = self.params
        yaw_w = clamp(P["MC_YAW_WEIGHT"], 0.0, 1.0)
        gains = (P["MC_ROLL_P"], P["MC_PITCH_P"], P["MC_YAW_P"])
        if yaw_w > 1e-4:
            gains = (gains[0], gains[1], gains[2] / yaw_w)
        qd = sp.attitude
        e_z = q_rotate(q, (0.0, 0.0, 1.0))
        e_z_d = q_rotate(qd, (0.0, 0.0, 1.0))
        qd_red = q_from_two_vectors(e_z, e_z_d)
        if abs(qd_red[1]) > 1.0 - 1e-5 or abs(qd_red[2]) > 1.0 - 1e-5:
            qd_red = qd  # roll/pitch near 180 deg: use the full setpoint
        else:
            qd_red = q_mul(qd_red, q)
        q_mix = q_canonical(q_mul(q_conj(qd_red), qd))
        w0 = clamp(q_mix[0], -1.0, 1.0)
        w3 = clamp(q_mix[3], -1.0, 1.0)
        q_mix = (math.cos(yaw_w * math.acos(w0)), 0.0, 0.0, math.sin(yaw_w * math.asin(w3)))
        qd = q_mul(qd_red, q_mix)
        qe = q_canonical(q_mul(q_conj(q), qd))
        rate = [2.0 * qe[1] * gains[0], 2.0 * qe[2] * gains[1], 2.0 * qe[3] * gains[2]]
        if _finite(sp.yawspeed):
            # Feed-forward yaw rate, expressed in body axes.
            zb = q_rotate(q_conj(q), (0.0, 0.0, 1.0))
            for i in range(3):
                rate[i] += zb[i] * sp.yawspeed
        lim = (
            math.radians(P["MC_ROLLRATE_MAX"]),
            math.radians(P["MC_PITCHRATE_MAX"]),
            math.radians(P["MC_YAWRATE_MAX"]),
        )
        return (
            clamp(rate[0], -lim[0], lim[0]),
            clamp(rate[1], -lim[1], lim[1]),
            clamp(rate[2], -lim[2], lim[2]),
        )


class RateController:
    """PX4 RateControl: PID on body rates with saturation-aware integrator."""

    def __init__(self, params: ParamStore) -> None:
        self.params = params
        self.integral = [0.0, 0.0, 0.0]
        self.saturated_pos = [False, False, False]
        self.saturated_neg = [False, False, False]
        self._last_rates: Vec3 = (0.0, 0.0, 0.0)
        self._rate_dot: list[float] = [0.0, 0.0, 0.0]

    def reset(self) -> None:
        self.integral = [0.0, 0.0, 0.0]

    def update(self, dt: float, rates: Vec3, rates_sp: Vec3, landed: bool) -> Vec3:
        P = self.params
        kp = (P["MC_ROLLRATE_P"], P["MC_PITCHRATE_P"], P["MC_YAWRATE_P"])
        ki = (P["MC_ROLLRATE_I"], P["MC_PITCHRATE_I"], P["MC_YAWRATE_I"])
        kd = (P["MC_ROLLRATE_D"], P["MC_PITCHRATE_D"], 0.0)
        lim = (P["MC_RR_INT_LIM"], P["MC_PR_INT_LIM"], P["MC_YR_INT_LIM"])
        # Angular acceleration, low-pass filtered (PX4 filters the D term ~30 Hz).
        alpha = dt / (dt + 1.0 / (2.0 * math.pi * 30.0))
        for i in range(3):
            raw = (rates[i] - self._last_rates[i]) / dt if dt > 0 else 0.0
            self._rate_dot[i] += alpha * (raw - self._rate_dot[i])
        self._last_rates = rates
        torque = [0.0, 0.0, 0.0]
        for i in range(3):
            err = rates_sp[i] - rates[i]
            torque[i] = kp[i] * err + self.integral[i] - kd[i] * self._rate_dot[i]
            if landed:
                continue  # PX4 does not integrate on the ground
            if (self.saturated_pos[i] and err > 0.0) or (self.saturated_neg[i] and err < 0.0):
                continue
            i_factor = err / math.radians(400.0)
            i_factor = max(0.0, 1.0 - i_factor * i_factor)
            self.integral[i] = clamp(
                self.integral[i] + i_factor * ki[i] * err * dt, -lim[i], lim[i]
            )
        return (torque[0], torque[1], torque[2])


# Normalised multirotor allocation for the SIH rotor layout:
# roll (-1, 1, 1, -1), pitch (1, -1, 1, -1), yaw (1, 1, -1, -1).
_ROLL = (-1.0, 1.0, 1.0, -1.0)
_PITCH = (1.0, -1.0, 1.0, -1.0)
_YAW = (1.0, 1.0, -1.0, -1.0)
_RP_SCALE = 1.0 / math.sqrt(2.0)  # PX4 normalises roll/pitch columns so each rotor gets 1/sqrt 2


@dataclass(frozen=True)
class MixerOutput:
    """The normalised motor commands of one control step, and whether the mixer saturated."""

    motors: tuple[float, float, float, float]
    saturated_pos: tuple[bool, bool, bool]
    saturated_neg: tuple[bool, bool, bool]


def mix(torque: Vec3, thrust: float) -> MixerOutput:
    """Torque (normalised) and collective thrust -> 4 motor commands in [0, 1].

    Airmode off, as PX4's sequential desaturation: roll/pitch first (thrust
    shifted, then roll/pitch scaled if they cannot fit), yaw last and reduced.
    """
    thrust = clamp(thrust, 0.0, 1.0)
    rp = [_RP_SCALE * (_ROLL[i] * torque[0] + _PITCH[i] * torque[1]) for i in range(4)]
    lo, hi = min(rp), max(rp)
    rp_gain = 1.0
    if hi - lo > 1.0:
        rp_gain = 1.0 / (hi - lo)
    rp = [r * rp_gain for r in rp]
    lo, hi = min(rp), max(rp)
    t = thrust
    if t + hi > 1.0:
        t = 1.0 - hi
    if t + lo < 0.0:
        t = -lo
    u = [t + rp[i] for i in range(4)]
    # Yaw: the largest gain that keeps every motor in [0, 1].
    yaw_gain = 1.0
    for i in range(4):
        y = _YAW[i] * torque[2]
        if y > 0.0 and u[i] + y > 1.0:
            yaw_gain = min(yaw_gain, (1.0 - u[i]) / y)
        elif y < 0.0 and u[i] + y < 0.0:
            yaw_gain = min(yaw_gain, u[i] / -y)
    yaw_gain = max(yaw_gain, 0.0)
    motors = tuple(clamp(u[i] + _YAW[i] * torque[2] * yaw_gain, 0.0, 1.0) for i in range(4))
    rp_sat = rp_gain < 1.0 or t != thrust
    sat_pos = (rp_sat and torque[0] > 0, rp_sat and torque[1] > 0, yaw_gain < 1.0 and torque[2] > 0)
    sat_neg = (rp_sat and torque[0] < 0, rp_sat and torque[1] < 0, yaw_gain < 1.0 and torque[2] < 0)
    return MixerOutput(motors, sat_pos, sat_neg)  # type: ignore[arg-type]


def yaw_of(q: Quat) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


__all__ = [
    "AttitudeController",
    "AttitudeSetpoint",
    "MixerOutput",
    "PositionController",
    "RateController",
    "RatesSetpoint",
    "TrajectorySetpoint",
    "mix",
    "thrust_to_attitude",
    "yaw_of",
]
