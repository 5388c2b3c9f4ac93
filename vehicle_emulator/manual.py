"""Manual control from a GCS joystick (MANUAL_CONTROL) and the modes it flies.

PX4's mavlink receiver maps MANUAL_CONTROL to its manual_control_setpoint:
pitch = x / 1000, roll = y / 1000, yaw = r / 1000 (all -1..1) and, for backwards
compatibility, throttle = z / 1000 * 2 - 1 (z in 0..1000, 500 is centre). Which source
counts is COM_RC_IN_MODE (0 RC only, 1 MAVLink only, 2 both, 3 RC or MAVLink, first
one kept, 4 none); the emulator has no RC, so the joystick counts unless it is 0 or 4.

The modes follow PX4's multicopter flight tasks:

- Position (POSCTL): the sticks command a horizontal velocity in the heading frame,
  up to MPC_VEL_MANUAL (deadzone MPC_HOLD_DZ, expo MPC_XY_MAN_EXPO), reached at
  MPC_ACC_HOR_MAX; centred sticks brake and then hold the position.
- Altitude (ALTCTL): roll/pitch sticks command a tilt, as horizontal acceleration
  tan(MPC_MAN_TILT_MAX) g at full stick; no horizontal position is held.
- Both: the throttle stick commands the climb rate (MPC_Z_VEL_MAX_UP / _DN, expo
  MPC_Z_MAN_EXPO); centred, the altitude is held. Yaw stick: yaw rate MPC_MAN_Y_MAX.
- Stabilized: the sticks command roll/pitch angles up to MPC_MAN_TILT_MAX and the
  throttle stick the collective thrust (MPC_MANTHR_MIN, hover at mid stick).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from protocol.frames import quat_from_euler

from .control import AttitudeSetpoint, TrajectorySetpoint
from .params import ParamStore
from .rotation import Vec3, clamp

NAN = math.nan
GRAVITY = 9.80665


def deadzone(v: float, dz: float) -> float:
    v = clamp(v, -1.0, 1.0)
    if abs(v) <= dz or dz >= 1.0:
        return 0.0
    return (v - math.copysign(dz, v)) / (1.0 - dz)


def expo(v: float, e: float) -> float:
    v = clamp(v, -1.0, 1.0)
    e = clamp(e, 0.0, 1.0)
    return (1.0 - e) * v + e * v * v * v


def expo_deadzone(v: float, e: float, dz: float) -> float:
    """PX4 math::expo_deadzone: the stick shaping of the manual flight tasks."""
    return expo(deadzone(v, dz), e)


@dataclass
class Sticks:
    """The last MANUAL_CONTROL, normalised as PX4 does, and when it came."""

    pitch: float = 0.0
    roll: float = 0.0
    throttle: float = 0.0  # -1..1, 0 = centre
    yaw: float = 0.0
    last: float = -math.inf
    ever: bool = False

    def receive(self, now: float, x: int, y: int, z: int, r: int) -> None:
        self.pitch = clamp(x / 1000.0, -1.0, 1.0)
        self.roll = clamp(y / 1000.0, -1.0, 1.0)
        self.throttle = clamp(z / 1000.0 * 2.0 - 1.0, -1.0, 1.0)
        self.yaw = clamp(r / 1000.0, -1.0, 1.0)
        self.last = now
        self.ever = True

    def present(self, now: float, timeout: float) -> bool:
        return now - self.last <= timeout


class ManualFlight:
    """The state the manual modes keep between steps: locks, ramps and the yaw setpoint."""

    def __init__(self) -> None:
        self.reset((0.0, 0.0, 0.0), 0.0)

    def reset(self, position: Vec3, yaw: float) -> None:
        self.hold_xy: tuple[float, float] | None = (position[0], position[1])
        self.hold_z: float | None = position[2]
        self.vel_sp = [0.0, 0.0]
        self.yaw_sp = yaw

    def _yaw(self, sticks: Sticks, p: ParamStore, dt: float) -> None:
        rate = expo_deadzone(sticks.yaw, p["MPC_YAW_EXPO"], p["MPC_HOLD_DZ"])
        self.yaw_sp = math.remainder(self.yaw_sp + rate * math.radians(p["MPC_MAN_Y_MAX"]) * dt,
                                     2.0 * math.pi)  # fmt: skip

    def _vertical(self, sticks: Sticks, position: Vec3, p: ParamStore) -> tuple[float, float]:
        """(z setpoint or NaN, vz setpoint or NaN) from the throttle stick."""
        s = expo_deadzone(sticks.throttle, p["MPC_Z_MAN_EXPO"], p["MPC_HOLD_DZ"])
        if s == 0.0:
            if self.hold_z is None:
                self.hold_z = position[2]
            return self.hold_z, NAN
        self.hold_z = None
        return NAN, -s * (p["MPC_Z_VEL_MAX_UP"] if s > 0 else p["MPC_Z_VEL_MAX_DN"])

    def position_mode(
        self, sticks: Sticks, position: Vec3, velocity: Vec3, yaw: float, p: ParamStore, dt: float
    ) -> TrajectorySetpoint:
        self._yaw(sticks, p, dt)
        dz = p["MPC_HOLD_DZ"]
        fwd = expo_deadzone(sticks.pitch, p["MPC_XY_MAN_EXPO"], dz)
        right = expo_deadzone(sticks.roll, p["MPC_XY_MAN_EXPO"], dz)
        vmax = p["MPC_VEL_MANUAL"]
        c, s = math.cos(self.yaw_sp), math.sin(self.yaw_sp)
        target = ((c * fwd - s * right) * vmax, (s * fwd + c * right) * vmax)
        # Ramp the velocity setpoint at MPC_ACC_HOR_MAX towards what the sticks ask.
        step = p["MPC_ACC_HOR_MAX"] * dt
        dvx, dvy = target[0] - self.vel_sp[0], target[1] - self.vel_sp[1]
        dn = math.hypot(dvx, dvy)
        if dn > step:
            dvx, dvy = dvx / dn * step, dvy / dn * step
        self.vel_sp = [self.vel_sp[0] + dvx, self.vel_sp[1] + dvy]
        z, vz = self._vertical(sticks, position, p)
        if fwd == 0.0 and right == 0.0 and math.hypot(*self.vel_sp) < 1e-3:
            # Sticks centred and braked: hold where the vehicle came to rest.
            if self.hold_xy is None and math.hypot(velocity[0], velocity[1]) < 0.5:
                self.hold_xy = (position[0], position[1])
            if self.hold_xy is not None:
                return TrajectorySetpoint(
                    (self.hold_xy[0], self.hold_xy[1], z), (NAN, NAN, vz), yaw=self.yaw_sp
                )
            return TrajectorySetpoint((NAN, NAN, z), (0.0, 0.0, vz), yaw=self.yaw_sp)
        self.hold_xy = None
        return TrajectorySetpoint(
            (NAN, NAN, z), (self.vel_sp[0], self.vel_sp[1], vz), yaw=self.yaw_sp
        )

    def altitude_mode(
        self, sticks: Sticks, position: Vec3, p: ParamStore, dt: float
    ) -> TrajectorySetpoint:
        self._yaw(sticks, p, dt)
        self.hold_xy = None
        self.vel_sp = [0.0, 0.0]
        k = math.tan(math.radians(p["MPC_MAN_TILT_MAX"])) * GRAVITY
        fwd, right = sticks.pitch * k, sticks.roll * k
        c, s = math.cos(self.yaw_sp), math.sin(self.yaw_sp)
        z, vz = self._vertical(sticks, position, p)
        return TrajectorySetpoint(
            (NAN, NAN, z),
            (NAN, NAN, vz),
            (c * fwd - s * right, s * fwd + c * right, NAN),
            yaw=self.yaw_sp,
        )

    def stabilized(self, sticks: Sticks, p: ParamStore, dt: float) -> AttitudeSetpoint:
        self._yaw(sticks, p, dt)
        self.hold_xy, self.hold_z = None, None
        tilt = math.radians(p["MPC_MAN_TILT_MAX"])
        q = quat_from_euler(sticks.roll * tilt, -sticks.pitch * tilt, self.yaw_sp)
        return AttitudeSetpoint(q, stick_thrust(sticks.throttle, p))


def stick_thrust(throttle: float, p: ParamStore) -> float:
    """PX4's manual thrust curve (MPC_THR_CURVE 0): low stick MPC_MANTHR_MIN, mid stick
    MPC_THR_HOVER, full stick MPC_THR_MAX, linear in between."""
    t = (clamp(throttle, -1.0, 1.0) + 1.0) / 2.0
    lo, hover, hi = p["MPC_MANTHR_MIN"], p["MPC_THR_HOVER"], p["MPC_THR_MAX"]
    if t < 0.5:
        return lo + (hover - lo) * t / 0.5
    return hover + (hi - hover) * (t - 0.5) / 0.5


__all__ = ["ManualFlight", "Sticks", "expo_deadzone", "stick_thrust"]
