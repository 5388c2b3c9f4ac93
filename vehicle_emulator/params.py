"""The vehicle's parameters: PX4 names, types and defaults.

Values live in one ParamStore; controllers and the commander read them by name
each time they need them, so a PARAM_SET takes effect at once, as in PX4.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

INT32 = 6  # MAV_PARAM_TYPE_INT32
REAL32 = 9  # MAV_PARAM_TYPE_REAL32


@dataclass(frozen=True)
class ParamSpec:
    """One PX4 parameter: name, MAVLink type, default, range, what it does here."""

    name: str
    type: int
    default: float
    minimum: float = -math.inf
    maximum: float = math.inf
    doc: str = ""


_R, _I = REAL32, INT32

SPECS: tuple[ParamSpec, ...] = (
    # Multicopter position control
    ParamSpec("MPC_XY_P", _R, 0.95, 0.0, 2.0, "horizontal position P gain"),
    ParamSpec("MPC_Z_P", _R, 1.0, 0.0, 2.0, "vertical position P gain"),
    ParamSpec("MPC_XY_VEL_P_ACC", _R, 1.8, 1.2, 5.0, "horizontal velocity P gain"),
    ParamSpec("MPC_XY_VEL_I_ACC", _R, 0.4, 0.0, 60.0, "horizontal velocity I gain"),
    ParamSpec("MPC_XY_VEL_D_ACC", _R, 0.2, 0.1, 2.0, "horizontal velocity D gain"),
    ParamSpec("MPC_Z_VEL_P_ACC", _R, 4.0, 2.0, 15.0, "vertical velocity P gain"),
    ParamSpec("MPC_Z_VEL_I_ACC", _R, 2.0, 0.2, 3.0, "vertical velocity I gain"),
    ParamSpec("MPC_Z_VEL_D_ACC", _R, 0.0, 0.0, 2.0, "vertical velocity D gain"),
    ParamSpec("MPC_XY_VEL_MAX", _R, 12.0, 0.0, 20.0, "maximum horizontal velocity"),
    ParamSpec("MPC_XY_CRUISE", _R, 5.0, 3.0, 20.0, "cruise speed in auto modes"),
    ParamSpec("MPC_Z_VEL_MAX_UP", _R, 3.0, 0.5, 8.0, "maximum ascent velocity"),
    ParamSpec("MPC_Z_VEL_MAX_DN", _R, 1.5, 0.5, 4.0, "maximum descent velocity"),
    ParamSpec("MPC_ACC_HOR", _R, 3.0, 2.0, 15.0, "horizontal acceleration in auto modes"),
    ParamSpec("MPC_TILTMAX_AIR", _R, 45.0, 20.0, 89.0, "maximum tilt in air, deg"),
    ParamSpec("MPC_THR_HOVER", _R, 0.5, 0.1, 0.8, "hover thrust"),
    ParamSpec("MPC_THR_MIN", _R, 0.12, 0.05, 0.5, "minimum collective thrust in air"),
    ParamSpec("MPC_THR_MAX", _R, 1.0, 0.0, 1.0, "maximum collective thrust"),
    ParamSpec("MPC_LAND_SPEED", _R, 0.7, 0.6, 4.0, "landing descent speed below MPC_LAND_ALT2"),
    ParamSpec("MPC_LAND_ALT1", _R, 10.0, 0.0, 122.0, "above: descend at MPC_Z_V_AUTO_DN"),
    ParamSpec("MPC_LAND_ALT2", _R, 5.0, 0.0, 122.0, "below: descend at MPC_LAND_SPEED"),
    ParamSpec("MPC_LAND_ALT3", _R, 1.0, 0.0, 122.0, "crawl height (no distance sensor: unused)"),
    ParamSpec("MPC_LAND_CRWL", _R, 0.3, 0.1, 10.0, "crawl speed (no distance sensor: unused)"),
    ParamSpec("MPC_Z_V_AUTO_DN", _R, 1.5, 0.5, 4.0, "auto-mode descent velocity"),
    ParamSpec("MPC_Z_V_AUTO_UP", _R, 3.0, 0.5, 8.0, "auto-mode ascent velocity"),
    ParamSpec("MPC_TKO_SPEED", _R, 1.5, 1.0, 5.0, "takeoff climb speed"),
    # Manual (joystick) flight: stick shaping and limits
    ParamSpec("MPC_POS_MODE", _I, 4, 0, 4, "position mode stick input: 4 acceleration based"),
    ParamSpec("MPC_VEL_MANUAL", _R, 10.0, 3.0, 20.0, "position mode maximum speed"),
    ParamSpec("MPC_ACC_HOR_MAX", _R, 5.0, 2.0, 15.0, "position mode maximum acceleration"),
    ParamSpec("MPC_HOLD_DZ", _R, 0.1, 0.0, 1.0, "stick deadzone for position/altitude hold"),
    ParamSpec("MPC_XY_MAN_EXPO", _R, 0.6, 0.0, 1.0, "horizontal stick expo"),
    ParamSpec("MPC_Z_MAN_EXPO", _R, 0.6, 0.0, 1.0, "throttle stick expo"),
    ParamSpec("MPC_YAW_EXPO", _R, 0.6, 0.0, 1.0, "yaw stick expo"),
    ParamSpec("MPC_MAN_Y_MAX", _R, 150.0, 0.0, 400.0, "maximum yaw rate from the stick, deg/s"),
    ParamSpec("MPC_MAN_TILT_MAX", _R, 35.0, 0.0, 90.0, "maximum tilt in manual modes, deg"),
    ParamSpec("MPC_MANTHR_MIN", _R, 0.08, 0.0, 1.0, "minimum manual thrust"),
    # Orbit
    ParamSpec("MC_ORBIT_RAD_MAX", _R, 1000.0, 1.0, 10000.0, "maximum orbit radius, m"),
    ParamSpec("MC_ORBIT_YAW_MOD", _I, 0, 0, 4, "orbit yaw behaviour by default"),
    # Follow Me
    ParamSpec("FLW_TGT_HT", _R, 8.0, 8.0, 1000.0, "follow height above home, m"),
    ParamSpec("FLW_TGT_DST", _R, 8.0, 1.0, 1000.0, "follow distance to the target, m"),
    ParamSpec("FLW_TGT_FA", _R, 180.0, -180.0, 180.0, "follow angle from the target course"),
    ParamSpec("FLW_TGT_ALT_M", _I, 0, 0, 2, "altitude mode: 0 2D, 1 terrain, 2 3D"),
    ParamSpec("FLW_TGT_MAX_VEL", _R, 5.0, 0.0, 20.0, "maximum follow speed, m/s"),
    ParamSpec("FLW_TGT_RS", _R, 0.1, 0.0, 1.0, "target estimate smoothing"),
    # Attitude and rate control
    ParamSpec("MC_ROLL_P", _R, 4.0, 0.0, 12.0),
    ParamSpec("MC_PITCH_P", _R, 4.0, 0.0, 12.0),
    ParamSpec("MC_YAW_P", _R, 2.8, 0.0, 5.0),
    ParamSpec("MC_YAW_WEIGHT", _R, 0.4, 0.0, 1.0),
    ParamSpec("MC_ROLLRATE_MAX", _R, 220.0, 0.0, 1800.0, "deg/s"),
    ParamSpec("MC_PITCHRATE_MAX", _R, 220.0, 0.0, 1800.0, "deg/s"),
    ParamSpec("MC_YAWRATE_MAX", _R, 200.0, 0.0, 1800.0, "deg/s"),
    ParamSpec("MC_ROLLRATE_P", _R, 0.15, 0.01, 0.5),
    ParamSpec("MC_ROLLRATE_I", _R, 0.2, 0.0, 1.0),
    ParamSpec("MC_ROLLRATE_D", _R, 0.003, 0.0, 0.01),
    ParamSpec("MC_RR_INT_LIM", _R, 0.3, 0.0, 1.0),
    ParamSpec("MC_PITCHRATE_P", _R, 0.15, 0.01, 0.6),
    ParamSpec("MC_PITCHRATE_I", _R, 0.2, 0.0, 1.0),
    ParamSpec("MC_PITCHRATE_D", _R, 0.003, 0.0, 0.01),
    ParamSpec("MC_PR_INT_LIM", _R, 0.3, 0.0, 1.0),
    ParamSpec("MC_YAWRATE_P", _R, 0.2, 0.0, 0.6),
    ParamSpec("MC_YAWRATE_I", _R, 0.1, 0.0, 0.6),
    ParamSpec("MC_YR_INT_LIM", _R, 0.3, 0.0, 1.0),
    # Commander and failsafes
    ParamSpec("COM_DISARM_LAND", _R, 2.0, -1.0, 20.0, "auto-disarm after landing, s"),
    ParamSpec("COM_DISARM_PRFLT", _R, 10.0, -1.0, 20.0, "auto-disarm if no takeoff, s"),
    ParamSpec("COM_OF_LOSS_T", _R, 1.0, 0.0, 60.0, "offboard loss timeout, s"),
    ParamSpec("COM_OBL_RC_ACT", _I, 0, 0, 7, "offboard loss action"),
    ParamSpec("COM_LOW_BAT_ACT", _I, 0, 0, 3, "0 warn, 1 RTL, 2 land, 3 RTL then land"),
    ParamSpec("MIS_TAKEOFF_ALT", _R, 2.5, 0.0, 1000.0, "takeoff altitude above home"),
    ParamSpec("RTL_RETURN_ALT", _R, 60.0, 0.0, 150.0, "RTL climb altitude above home"),
    ParamSpec("RTL_DESCEND_ALT", _R, 30.0, 2.0, 100.0),
    ParamSpec("NAV_ACC_RAD", _R, 10.0, 0.05, 200.0, "waypoint acceptance radius, m"),
    ParamSpec("NAV_MC_ALT_RAD", _R, 0.8, 0.05, 200.0, "waypoint altitude acceptance, m"),
    ParamSpec("GF_ACTION", _I, 2, 0, 5),
    ParamSpec("GF_MAX_HOR_DIST", _R, 0.0, 0.0, 10000.0),
    ParamSpec("GF_MAX_VER_DIST", _R, 0.0, 0.0, 10000.0),
    ParamSpec("GF_ALTMODE", _I, 0, 0, 1, "0 WGS84, 1 AMSL"),
    ParamSpec("GF_SOURCE", _I, 0, 0, 1, "0 global position, 1 GPS"),
    ParamSpec("GF_COUNT", _I, -1, -1, 10, "breaches before acting"),
    ParamSpec("GF_PREDICT", _I, 1, 0, 1, "pre-emptive geofence"),
    # Failsafes QGroundControl's Safety page shows (PX4 defaults)
    ParamSpec("NAV_RCL_ACT", _I, 2, 0, 6, "RC loss: 0 off 1 Hold 2 Return 3 Land 5 Term 6 Disarm"),
    ParamSpec("NAV_DLL_ACT", _I, 0, 0, 6, "data link loss action, same values as NAV_RCL_ACT"),
    ParamSpec("COM_DL_LOSS_T", _I, 10, 5, 300, "data link loss timeout, s"),
    ParamSpec("COM_RC_LOSS_T", _R, 0.5, 0.0, 35.0, "RC loss timeout, s"),
    ParamSpec("COM_RCL_EXCEPT", _I, 0, 0, 31, "modes without RC loss failsafe (bitmask)"),
    ParamSpec("COM_RC_IN_MODE", _I, 3, 0, 4, "3: RC or joystick, first one seen"),
    ParamSpec("COM_FAIL_ACT_T", _R, 5.0, 0.0, 25.0, "hold before a failsafe action, s"),
    ParamSpec("COM_HLDL_LOSS_T", _I, 120, 60, 3600, "high-latency link loss timeout, s"),
    ParamSpec("COM_ACT_FAIL_ACT", _I, 0, 0, 4, "motor failure action"),
    ParamSpec("COM_POSCTL_NAVL", _I, 0, 0, 1, "position control navigation loss response"),
    ParamSpec("RTL_LAND_DELAY", _R, 0.0, -1.0, 300.0, "loiter before landing in RTL, s"),
    ParamSpec("RTL_MIN_DIST", _R, 10.0, 0.5, 100.0, "closer than this: return at current alt"),
    ParamSpec("RTL_TYPE", _I, 0, 0, 3, "0: return to home"),
    ParamSpec("RTL_CONE_ANG", _I, 45, 0, 90, "return altitude cone half angle, deg"),
    ParamSpec("SYS_FAILURE_EN", _I, 0, 0, 1, "allow failure injection"),
    ParamSpec("EKF2_NOAID_TOUT", _I, 5000000, 500000, 10000000, "dead reckoning limit, us"),
    ParamSpec("FD_FAIL_R", _I, 60, 60, 180, "roll failure threshold, deg"),
    ParamSpec("FD_FAIL_P", _I, 60, 60, 180, "pitch failure threshold, deg"),
    ParamSpec("FD_FAIL_R_TTRI", _R, 0.3, 0.02, 5.0, "roll failure trigger time, s"),
    ParamSpec("FD_FAIL_P_TTRI", _R, 0.3, 0.02, 5.0, "pitch failure trigger time, s"),
    ParamSpec("CBRK_FLIGHTTERM", _I, 121212, 0, 121212, "121212: no termination on failure"),
    # Airframe and system (QGroundControl reads these on connect)
    ParamSpec("SYS_AUTOSTART", _I, 10040, 0, 9999999, "airframe: 10040 SIH quadrotor X"),
    ParamSpec("SYS_AUTOCONFIG", _I, 0, 0, 2),
    ParamSpec("SYS_HITL", _I, 0, -1, 2),
    ParamSpec("MAV_TYPE", _I, 2, 0, 22, "MAV_TYPE_QUADROTOR"),
    ParamSpec("SENS_BOARD_ROT", _I, 0, -1, 40),
    ParamSpec("CAL_ACC0_ID", _I, 1310988, 0, 2147483647, "calibrated accelerometer device id"),
    ParamSpec("CAL_GYRO0_ID", _I, 1310988, 0, 2147483647, "calibrated gyroscope device id"),
    ParamSpec("CAL_MAG0_ID", _I, 197388, 0, 2147483647, "calibrated magnetometer device id"),
    ParamSpec("RC_MAP_ROLL", _I, 0, 0, 18),
    ParamSpec("RC_MAP_PITCH", _I, 0, 0, 18),
    ParamSpec("RC_MAP_YAW", _I, 0, 0, 18),
    ParamSpec("RC_MAP_THROTTLE", _I, 0, 0, 18),
    ParamSpec("RC_MAP_FLTMODE", _I, 0, 0, 18),
    ParamSpec("COM_FLTMODE1", _I, -1, -1, 13),
    ParamSpec("COM_FLTMODE2", _I, -1, -1, 13),
    ParamSpec("COM_FLTMODE3", _I, -1, -1, 13),
    ParamSpec("COM_FLTMODE4", _I, -1, -1, 13),
    ParamSpec("COM_FLTMODE5", _I, -1, -1, 13),
    ParamSpec("COM_FLTMODE6", _I, -1, -1, 13),
    # Battery
    ParamSpec("BAT1_N_CELLS", _I, 4, 1, 16),
    ParamSpec("BAT1_CAPACITY", _R, 5000.0, -1.0, 100000.0, "mAh"),
    ParamSpec("BAT1_V_CHARGED", _R, 4.05, 0.0, 5.0, "full cell voltage"),
    ParamSpec("BAT1_V_EMPTY", _R, 3.6, 0.0, 5.0, "empty cell voltage"),
    ParamSpec("BAT1_SOURCE", _I, 0, -1, 2),
    ParamSpec("BAT_LOW_THR", _R, 0.15, 0.12, 0.5),
    ParamSpec("BAT_CRIT_THR", _R, 0.07, 0.05, 0.5),
    ParamSpec("BAT_EMERGEN_THR", _R, 0.05, 0.03, 0.5),
    # Simulation-in-hardware model (PX4 SIH names)
    ParamSpec("SIH_MASS", _R, 1.0, 0.1, 50.0, "kg"),
    ParamSpec("SIH_IXX", _R, 0.025, 0.0, 10.0, "kg m^2"),
    ParamSpec("SIH_IYY", _R, 0.025, 0.0, 10.0, "kg m^2"),
    ParamSpec("SIH_IZZ", _R, 0.030, 0.0, 10.0, "kg m^2"),
    ParamSpec("SIH_T_MAX", _R, 5.0, 0.0, 100.0, "max thrust per rotor, N"),
    ParamSpec("SIH_Q_MAX", _R, 0.1, 0.0, 10.0, "max torque per rotor, N m"),
    ParamSpec("SIH_L_ROLL", _R, 0.2, 0.0, 2.0, "roll arm, m"),
    ParamSpec("SIH_L_PITCH", _R, 0.2, 0.0, 2.0, "pitch arm, m"),
    ParamSpec("SIH_KDV", _R, 1.0, 0.0, 10.0, "linear drag, N s/m"),
    ParamSpec("SIH_KDW", _R, 0.025, 0.0, 10.0, "angular drag, N m s/rad"),
    ParamSpec("SIH_T_TAU", _R, 0.05, 0.0, 1.0, "motor time constant, s"),
    # Emulator extras (not PX4): collisions
    ParamSpec("SIM_VEH_RADIUS", _R, 0.25, 0.0, 5.0, "vehicle radius for collisions, m"),
    ParamSpec("SIM_CRASH_ON_COL", _I, 1, 0, 1, "1: a collision stops the motors"),
    ParamSpec("SIM_CRASH_SPEED", _R, 3.0, 0.5, 50.0, "ground impact faster: a crash, m/s"),
    ParamSpec("MAV_SYS_ID", _I, 1, 1, 250),
)

_BY_NAME = {s.name: s for s in SPECS}


class ParamError(ValueError):
    """Unknown parameter or value out of range."""


class ParamStore:
    """Named parameter values, PX4 style: one table, fixed order, typed."""

    def __init__(self) -> None:
        self._values: dict[str, float] = {s.name: s.default for s in SPECS}
        self._names = [s.name for s in SPECS]

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __len__(self) -> int:
        return len(self._names)

    def names(self) -> list[str]:
        return list(self._names)

    def index(self, name: str) -> int:
        return self._names.index(name)

    def name_at(self, index: int) -> str:
        return self._names[index]

    def spec(self, name: str) -> ParamSpec:
        try:
            return _BY_NAME[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def set(self, name: str, value: float) -> float:
        """Store value (rounded for integers); returns what was stored."""
        spec = self.spec(name)
        value = float(value)
        if not math.isfinite(value):
            raise ParamError(f"{name}: value must be finite, got {value}")
        if spec.type == INT32:
            value = float(round(value))
        if not spec.minimum <= value <= spec.maximum:
            raise ParamError(f"{name}: {value:g} outside [{spec.minimum:g}, {spec.maximum:g}]")
        self._values[name] = value
        return value

    def set_from_text(self, assignment: str) -> None:
        """Apply NAME=VALUE (command-line form)."""
        name, sep, text = assignment.partition("=")
        if not sep:
            raise ParamError(f"expected NAME=VALUE, got {assignment!r}")
        try:
            value = float(text)
        except ValueError:
            raise ParamError(f"{name}: not a number: {text!r}") from None
        self.set(name.strip(), value)


def encode_bytewise(value: float, param_type: int) -> float:
    """PX4 puts an integer's bytes into PARAM_VALUE's float field unchanged."""
    if param_type == INT32:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def decode_bytewise(raw: float, param_type: int) -> float:
    if param_type == INT32:
        return float(struct.unpack("<i", struct.pack("<f", raw))[0])
    return float(raw)
