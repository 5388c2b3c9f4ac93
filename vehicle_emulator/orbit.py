"""PX4's multicopter orbit (MAV_CMD_DO_ORBIT): circle a centre at a radius and speed.

Command semantics (MAVLink DO_ORBIT as PX4's FlightTaskOrbit reads it): param1 radius,
positive clockwise seen from above, negative counter-clockwise, NaN: keep (1 m at
first); param2 tangential speed, NaN: keep (1 m/s at first); param3 yaw behaviour
(ORBIT_YAW_BEHAVIOUR, NaN: MC_ORBIT_YAW_MOD); centre lat/lon NaN: the vehicle's
position (or the current centre while already orbiting); altitude NaN: the current
one. The radius is limited to [1, MC_ORBIT_RAD_MAX], the speed to MPC_XY_VEL_MAX and to
what MPC_ACC_HOR allows as centripetal acceleration (v^2 / r).

Flying: far off the circle the vehicle first goes to its nearest point; on it, a point
runs round the circle at the orbit's angular speed and the vehicle tracks it as PX4's
position controller tracks a trajectory: position, the tangential velocity and the
centripetal acceleration as feed-forward (so drag cannot make it fall behind).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from protocol.mavlink import mavlink

from .control import TrajectorySetpoint
from .params import ParamStore
from .rotation import Vec3

M = mavlink
NAN = math.nan
RADIUS_MIN = 1.0
APPROACH_M = 1.5  # farther than this from the circle: fly to it first


@dataclass
class Orbit:
    """PX4's orbit mode: centre, radius (sign = direction), speed, yaw behaviour."""

    center: tuple[float, float] = (0.0, 0.0)
    z: float = 0.0
    radius: float = 1.0  # m, > 0
    velocity: float = 1.0  # m/s tangential, > 0 clockwise
    yaw_behaviour: int = M.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER
    initial_yaw: float = 0.0
    approaching: bool = True
    angle: float = 0.0  # of the running point, NED (atan2(east, north) about the centre)

    def configure(
        self,
        p: tuple,
        center: tuple[float, float] | None,
        z: float,
        position: Vec3,
        yaw: float,
        params: ParamStore,
        active: bool,
    ) -> None:
        """Apply a DO_ORBIT (params as the command carries them; centre and z local,
        None / NaN where the command left them to the vehicle)."""
        radius = (
            p[0]
            if math.isfinite(p[0]) and p[0] != 0
            else self.radius * math.copysign(1.0, self.velocity)
        )
        speed = abs(p[1]) if math.isfinite(p[1]) else abs(self.velocity)
        r = min(max(abs(radius), RADIUS_MIN), params["MC_ORBIT_RAD_MAX"])
        vmax = min(params["MPC_XY_VEL_MAX"], math.sqrt(params["MPC_ACC_HOR"] * r))
        self.radius = r
        self.velocity = math.copysign(min(speed, vmax), radius)
        if math.isfinite(p[2]):
            yb = int(p[2])
        elif not active:
            yb = int(params["MC_ORBIT_YAW_MOD"])
        else:
            yb = self.yaw_behaviour
        if yb != M.ORBIT_YAW_BEHAVIOUR_UNCHANGED and 0 <= yb < M.ORBIT_YAW_BEHAVIOUR_ENUM_END:
            self.yaw_behaviour = yb
        if center is not None:
            self.center = center
        elif not active:
            self.center = (position[0], position[1])
        if math.isfinite(z):
            self.z = z
        elif not active:
            self.z = position[2]
        if not active:
            self.initial_yaw = yaw
        self.approaching = True

    def setpoint(self, position: Vec3, yaw: float, dt: float) -> TrajectorySetpoint:
        cx, cy = self.center
        dx, dy = position[0] - cx, position[1] - cy
        d = math.hypot(dx, dy)
        if d < 1e-3:
            ux, uy = math.cos(yaw), math.sin(yaw)
        else:
            ux, uy = dx / d, dy / d
        off = self.radius - d
        here = math.atan2(uy, ux)
        if self.approaching and abs(off) <= APPROACH_M * 0.5:
            self.approaching = False
            self.angle = here
        elif abs(off) > APPROACH_M:
            self.approaching = True
        if self.approaching:
            target = (cx + ux * self.radius, cy + uy * self.radius, self.z)
            return TrajectorySetpoint(target, yaw=self._yaw(ux, uy, yaw))
        v, r = self.velocity, self.radius
        omega = v / r  # positive: the NED angle grows, north -> east, clockwise from above
        self.angle = math.remainder(self.angle + omega * dt, 2.0 * math.pi)
        # Never run more than a quarter turn ahead of (or behind) the vehicle.
        lead = math.remainder(self.angle - here, 2.0 * math.pi)
        limit = min(math.pi / 4, 3.0 / r)
        if abs(lead) > limit:
            self.angle = here + math.copysign(limit, lead)
        ca, sa = math.cos(self.angle), math.sin(self.angle)
        a = v * v / r
        return TrajectorySetpoint(
            (cx + r * ca, cy + r * sa, self.z),
            (-sa * v, ca * v, NAN),
            (-ca * a, -sa * a, NAN),
            yaw=self._yaw(ux, uy, yaw),
        )

    def _yaw(self, ux: float, uy: float, yaw: float) -> float:
        yb = self.yaw_behaviour
        if yb == M.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER:
            return math.atan2(-uy, -ux)
        if yb == M.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TANGENT_TO_CIRCLE:
            return math.atan2(ux * math.copysign(1.0, self.velocity),
                              -uy * math.copysign(1.0, self.velocity))  # fmt: skip
        if yb == M.ORBIT_YAW_BEHAVIOUR_UNCONTROLLED:
            return NAN
        return self.initial_yaw  # HOLD_INITIAL_HEADING, RC_CONTROLLED (no RC yaw here)


__all__ = ["Orbit"]
