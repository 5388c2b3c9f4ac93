"""PX4 custom-mode encoding (px4_custom_mode.h), which pymavlink does not define.

custom_mode = (main << 16) | (sub << 24), carried in HEARTBEAT.custom_mode and
in DO_SET_MODE (param2 main, param3 sub).
"""

from __future__ import annotations

from enum import IntEnum


class MainMode(IntEnum):
    """PX4's main modes (PX4_CUSTOM_MAIN_MODE_*), bits 16..23 of custom_mode."""

    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7


class AutoSubMode(IntEnum):
    """PX4's AUTO sub-modes (PX4_CUSTOM_SUB_MODE_AUTO_*), bits 24..31 of custom_mode."""

    NONE = 0
    READY = 1
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6
    FOLLOW_TARGET = 8


class PosctlSubMode(IntEnum):
    """PX4's POSCTL sub-modes (PX4_CUSTOM_SUB_MODE_POSCTL_*); Orbit is reported as one."""

    POSCTL = 0
    ORBIT = 1


class FlightMode(IntEnum):
    """The modes the emulator flies, valued by their PX4 custom_mode word."""

    MANUAL = MainMode.MANUAL << 16
    ALTCTL = MainMode.ALTCTL << 16
    POSCTL = MainMode.POSCTL << 16
    STABILIZED = MainMode.STABILIZED << 16
    OFFBOARD = MainMode.OFFBOARD << 16
    TAKEOFF = (MainMode.AUTO << 16) | (AutoSubMode.TAKEOFF << 24)
    HOLD = (MainMode.AUTO << 16) | (AutoSubMode.LOITER << 24)
    MISSION = (MainMode.AUTO << 16) | (AutoSubMode.MISSION << 24)
    RTL = (MainMode.AUTO << 16) | (AutoSubMode.RTL << 24)
    LAND = (MainMode.AUTO << 16) | (AutoSubMode.LAND << 24)
    ORBIT = (MainMode.POSCTL << 16) | (PosctlSubMode.ORBIT << 24)
    FOLLOW_ME = (MainMode.AUTO << 16) | (AutoSubMode.FOLLOW_TARGET << 24)

    @property
    def main(self) -> int:
        return (self.value >> 16) & 0xFF

    @property
    def sub(self) -> int:
        return (self.value >> 24) & 0xFF

    @property
    def is_auto_or_offboard(self) -> bool:
        return self.main in (MainMode.AUTO, MainMode.OFFBOARD)

    @property
    def label(self) -> str:
        """The mode's name as PX4 and QGroundControl show it (``Hold``, ``Offboard``)."""
        return MODE_LABELS.get(self, self.name.title())


MODE_LABELS: dict[FlightMode, str] = {
    FlightMode.MANUAL: "Manual",
    FlightMode.ALTCTL: "Altitude",
    FlightMode.POSCTL: "Position",
    FlightMode.STABILIZED: "Stabilized",
    FlightMode.OFFBOARD: "Offboard",
    FlightMode.TAKEOFF: "Takeoff",
    FlightMode.HOLD: "Hold",
    FlightMode.MISSION: "Mission",
    FlightMode.RTL: "Return",
    FlightMode.LAND: "Land",
    FlightMode.ORBIT: "Orbit",
    FlightMode.FOLLOW_ME: "Follow Me",
}


def encode_custom_mode(main: int, sub: int = 0) -> int:
    return ((int(main) & 0xFF) << 16) | ((int(sub) & 0xFF) << 24)


def decode_custom_mode(custom_mode: int) -> FlightMode | None:
    """The FlightMode of a HEARTBEAT custom_mode word, or None if unknown."""
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    if main != MainMode.AUTO and not (main == MainMode.POSCTL and sub == PosctlSubMode.ORBIT):
        sub = 0
    try:
        return FlightMode(encode_custom_mode(main, sub))
    except ValueError:
        return None


# PX4 SITL ports for instance i (px4-rc.mavlink).
OFFBOARD_LOCAL_PORT = 14580
OFFBOARD_REMOTE_PORT = 14540
GCS_LOCAL_PORT = 18570
GCS_REMOTE_PORT = 14550
# Instance i's offboard link sends to 14540 + i and listens on 14580 + i: from instance 40
# on, 14540 + i is instance i - 40's own port. PX4 SITL's plan holds 40 vehicles.
SITL_MAX_VEHICLES = OFFBOARD_LOCAL_PORT - OFFBOARD_REMOTE_PORT

# PX4's default home / geodetic origin (SITL).
DEFAULT_ORIGIN = (47.397742, 8.545594, 488.0)
