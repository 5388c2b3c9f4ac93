"""PX4's Follow Me (AUTO.FOLLOW_TARGET): follow the FOLLOW_TARGET a GCS streams.

PX4's mavlink receiver takes a FOLLOW_TARGET with a position (est_capabilities bit 0)
and, with bit 1, its velocity. The follow-target flight task keeps the vehicle
FLW_TGT_DST from the target at FLW_TGT_FA degrees from the target's course (0 in front,
90 to its right, 180 behind, -90 left), FLW_TGT_HT above home (FLW_TGT_ALT_M 0: 2D
tracking; 2: 3D, above the target's own altitude), facing the target, no faster than
FLW_TGT_MAX_VEL. FLW_TGT_RS (0..1) is how smoothly the target estimate follows the
reports: 0 follows them at once, larger is smoother. Without a report for
``TARGET_TIMEOUT_S`` the vehicle holds where it is, as PX4 does when the target is lost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .control import TrajectorySetpoint
from .params import ParamStore
from .rotation import Vec3

NAN = math.nan
TARGET_TIMEOUT_S = 1.5
MIN_COURSE_SPEED = 0.5  # m/s: slower than this the target's course is kept as it was


@dataclass
class FollowTarget:
    """PX4's follow-me: the FOLLOW_TARGET stream and the FLW_TGT_* geometry."""

    last: float = -math.inf
    position: Vec3 = (0.0, 0.0, 0.0)  # target, local NED (filtered)
    velocity: Vec3 = (0.0, 0.0, 0.0)
    course: float = 0.0  # rad, NED
    _hold: Vec3 | None = None

    def receive(
        self, now: float, position: Vec3, velocity: Vec3 | None, params: ParamStore
    ) -> None:
        """One FOLLOW_TARGET, already in local NED."""
        vel = velocity if velocity is not None else (0.0, 0.0, 0.0)
        if now - self.last > TARGET_TIMEOUT_S:
            self.position, self.velocity = position, vel
        else:
            k = 1.0 - min(max(params["FLW_TGT_RS"], 0.0), 0.99)
            p, v = self.position, self.velocity
            self.position = tuple(p[i] + k * (position[i] - p[i]) for i in range(3))  # type: ignore[assignment]
            self.velocity = tuple(v[i] + k * (vel[i] - v[i]) for i in range(3))  # type: ignore[assignment]
        if math.hypot(self.velocity[0], self.velocity[1]) > MIN_COURSE_SPEED:
            self.course = math.atan2(self.velocity[1], self.velocity[0])
        self.last = now

    def present(self, now: float) -> bool:
        return now - self.last <= TARGET_TIMEOUT_S

    def setpoint(
        self,
        now: float,
        position: Vec3,
        velocity: Vec3,
        yaw: float,
        home: Vec3,
        p: ParamStore,
    ) -> TrajectorySetpoint:
        if not self.present(now):
            # Target lost: hold where braking at MPC_ACC_HOR brings the vehicle to rest.
            if self._hold is None:
                k = math.hypot(velocity[0], velocity[1]) / (2.0 * max(p["MPC_ACC_HOR"], 0.1))
                self._hold = (position[0] + velocity[0] * k, position[1] + velocity[1] * k,
                              position[2])  # fmt: skip
            return TrajectorySetpoint(self._hold, yaw=yaw)
        self._hold = None
        dt = now - self.last
        tx = self.position[0] + self.velocity[0] * dt
        ty = self.position[1] + self.velocity[1] * dt
        angle = self.course + math.radians(p["FLW_TGT_FA"])
        dist = p["FLW_TGT_DST"]
        x, y = tx + math.cos(angle) * dist, ty + math.sin(angle) * dist
        if int(p["FLW_TGT_ALT_M"]) == 2:
            z = self.position[2] - p["FLW_TGT_HT"]
        else:
            z = home[2] - p["FLW_TGT_HT"]
        vmax = p["FLW_TGT_MAX_VEL"]
        vx, vy = self.velocity[0], self.velocity[1]
        vh = math.hypot(vx, vy)
        if vh > vmax:
            vx, vy = vx / vh * vmax, vy / vh * vmax
        # Limit the approach too: the position error is at most what vmax covers in 1 s.
        ex, ey = x - position[0], y - position[1]
        e = math.hypot(ex, ey)
        reach = vmax / max(p["MPC_XY_P"], 1e-3)
        if e > reach:
            x, y = position[0] + ex / e * reach, position[1] + ey / e * reach
        face = math.atan2(ty - position[1], tx - position[0])
        if math.hypot(tx - position[0], ty - position[1]) < 0.5:
            face = yaw
        return TrajectorySetpoint((x, y, z), (vx, vy, NAN), yaw=face)


__all__ = ["FollowTarget"]
