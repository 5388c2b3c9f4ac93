"""Failure injection as PX4 takes it: MAV_CMD_INJECT_FAILURE behind SYS_FAILURE_EN.

param1 is the failure unit (MAVLink FAILURE_UNIT), param2 the failure type
(FAILURE_TYPE), param3 the instance (0: all instances of the unit, else 1-based).
With SYS_FAILURE_EN 0 PX4's commander denies the command and says so; a unit/type
combination nobody simulates is answered UNSUPPORTED, as PX4's failure injector does.

What the emulator simulates:

- ``FAILURE_UNIT_SYSTEM_MOTOR`` OFF / OK: that motor produces no thrust (instance 0:
  all of them). A quadrotor cannot fly on three motors: it loses control and falls.
- ``FAILURE_UNIT_SENSOR_GPS`` OFF / OK: no GPS fix. The global position goes at once;
  the local position estimate dead-reckons until EKF2_NOAID_TOUT and is then invalid,
  and position-controlled modes fail over as PX4's failsafe does (to a descent).
- ``FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL`` OFF / OK: every MAVLink link of the vehicle
  goes silent in both directions until the failure is cleared. The one frame still
  heard is the INJECT_FAILURE that clears it (on PX4 that is typed into the shell;
  here it would otherwise never end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from protocol.mavlink import mavlink

M = mavlink

MOTORS = 4


@dataclass
class Failures:
    """The failures currently injected into one vehicle."""

    motors_off: set[int] = field(default_factory=set)  # 0-based motor indices
    gps_off_since: float | None = None  # simulation s when the GPS went off
    link_down: bool = False

    @property
    def gps_off(self) -> bool:
        return self.gps_off_since is not None

    def motor_gains(self) -> tuple[float, float, float, float]:
        g = [0.0 if i in self.motors_off else 1.0 for i in range(MOTORS)]
        return (g[0], g[1], g[2], g[3])

    def local_position_valid(self, now: float, noaid_timeout_s: float) -> bool:
        """PX4's EKF2 keeps a horizontal estimate for EKF2_NOAID_TOUT without aiding."""
        return self.gps_off_since is None or now - self.gps_off_since < noaid_timeout_s

    def inject(self, unit: float, kind: float, instance: float, now: float) -> tuple[int, str]:
        """Apply one INJECT_FAILURE: (MAV_RESULT, STATUSTEXT to say or "")."""
        if not all(math.isfinite(v) for v in (unit, kind)):
            return M.MAV_RESULT_DENIED, ""
        u, t = int(unit), int(kind)
        i = int(instance) if math.isfinite(instance) else 0
        if t not in (M.FAILURE_TYPE_OK, M.FAILURE_TYPE_OFF):
            return M.MAV_RESULT_UNSUPPORTED, ""
        off = t == M.FAILURE_TYPE_OFF
        if u == M.FAILURE_UNIT_SYSTEM_MOTOR:
            if not 0 <= i <= MOTORS:
                return M.MAV_RESULT_DENIED, ""
            which = set(range(MOTORS)) if i == 0 else {i - 1}
            if off:
                self.motors_off |= which
            else:
                self.motors_off -= which
            name = "all motors" if i == 0 else f"motor {i}"
            return M.MAV_RESULT_ACCEPTED, f"Failure injected: {name} {'off' if off else 'ok'}"
        if u == M.FAILURE_UNIT_SENSOR_GPS:
            if off and self.gps_off_since is None:
                self.gps_off_since = now
            elif not off:
                self.gps_off_since = None
            return M.MAV_RESULT_ACCEPTED, f"Failure injected: GPS {'off' if off else 'ok'}"
        if u == M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL:
            self.link_down = off
            return M.MAV_RESULT_ACCEPTED, f"Failure injected: MAVLink {'off' if off else 'ok'}"
        return M.MAV_RESULT_UNSUPPORTED, ""


def clears_link_failure(msg) -> bool:
    """True for the INJECT_FAILURE (COMMAND_LONG or COMMAND_INT) that restores MAVLink."""
    if msg.get_type() not in ("COMMAND_LONG", "COMMAND_INT"):
        return False
    return (
        msg.command == M.MAV_CMD_INJECT_FAILURE
        and int(msg.param1) == M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL
        and int(msg.param2) == M.FAILURE_TYPE_OK
    )


__all__ = ["Failures", "clears_link_failure"]
