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
_INF = math.inf


def _stored(name: str, type_: int, default: float, lo: float, hi: float, what: str) -> ParamSpec:
    """A PX4 parameter the emulator stores and reports but does not act on."""
    return ParamSpec(name, type_, default, lo, hi, f"{what} (stored, not acted on)")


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
    # From here on: PX4 parameters stored and reported as PX4's parameter reference
    # gives them (name, type, default, min, max; an open bound is infinite), so that
    # clients reading or setting them find them. The emulator does not act on these.
    # Multicopter position control (mc_pos_control)
    _stored("MPC_TILTMAX_LND", _R, 12.0, 5.0, 89.0, "maximum tilt in the takeoff ramp, deg"),
    _stored("MPC_ACC_DECOUPLE", _I, 1, -_INF, _INF, "decouple tilt from vertical accel"),
    _stored("MPC_USE_HTE", _I, 1, -_INF, _INF, "hover thrust estimator"),
    _stored("MPC_THR_XY_MARG", _R, 0.3, 0.0, 0.5, "horizontal thrust margin"),
    _stored("MPC_VELD_LP", _R, 5.0, 0.0, 10.0, "velocity derivative low pass, Hz"),
    _stored("MPC_JERK_AUTO", _R, 4.0, 1.0, 80.0, "jerk limit in auto modes, m/s^3"),
    _stored("MPC_XY_TRAJ_P", _R, 0.5, 0.1, 1.0, "trajectory position error P gain"),
    _stored("MPC_XY_ERR_MAX", _R, 2.0, 0.1, 10.0, "trajectory generator error limit, m"),
    _stored("MPC_YAWRAUTO_MAX", _R, 60.0, 5.0, 360.0, "auto-mode yaw rate limit, deg/s"),
    _stored("MPC_YAWRAUTO_ACC", _R, 20.0, 5.0, 360.0, "auto-mode yaw accel, deg/s^2"),
    _stored("MPC_YAW_MODE", _I, 0, 0, 4, "heading in auto modes: 0 towards waypoint"),
    _stored("MPC_VEL_MAN_SIDE", _R, -1.0, -1.0, 20.0, "position mode sideways speed, m/s"),
    _stored("MPC_VEL_MAN_BACK", _R, -1.0, -1.0, 20.0, "position mode backward speed, m/s"),
    _stored("MPC_JERK_MAX", _R, 8.0, 0.5, 500.0, "position mode jerk limit, m/s^3"),
    _stored("MPC_TKO_RAMP_T", _R, 3.0, 0.0, 5.0, "smooth takeoff ramp time constant, s"),
    _stored("MPC_THR_CURVE", _I, 0, -_INF, _INF, "stabilized throttle curve"),
    _stored("MPC_ACC_UP_MAX", _R, 4.0, 2.0, 15.0, "maximum upward acceleration, m/s^2"),
    _stored("MPC_ACC_DOWN_MAX", _R, 3.0, 2.0, 15.0, "maximum downward acceleration, m/s^2"),
    _stored("MPC_MAN_Y_TAU", _R, 0.08, 0.0, 5.0, "manual yaw rate filter time constant, s"),
    _stored("MPC_ALT_MODE", _I, 2, 0, 2, "altitude reference: 2 terrain hold"),
    _stored("MPC_HOLD_MAX_XY", _R, 0.8, 0.0, 3.0, "horizontal speed for position hold, m/s"),
    _stored("MPC_HOLD_MAX_Z", _R, 0.6, 0.0, 3.0, "vertical speed for position hold, m/s"),
    # Multicopter rate control (mc_rate_control)
    _stored("MC_ROLLRATE_FF", _R, 0.0, 0.0, _INF, "roll rate feedforward"),
    _stored("MC_ROLLRATE_K", _R, 1.0, 0.01, 5.0, "roll rate controller gain"),
    _stored("MC_PITCHRATE_FF", _R, 0.0, 0.0, _INF, "pitch rate feedforward"),
    _stored("MC_PITCHRATE_K", _R, 1.0, 0.01, 5.0, "pitch rate controller gain"),
    _stored("MC_YAWRATE_D", _R, 0.0, 0.0, _INF, "yaw rate D gain"),
    _stored("MC_YAWRATE_FF", _R, 0.0, 0.0, _INF, "yaw rate feedforward"),
    _stored("MC_YAWRATE_K", _R, 1.0, 0.01, 5.0, "yaw rate controller gain"),
    _stored("MC_BAT_SCALE_EN", _I, 0, -_INF, _INF, "battery power level scaler"),
    _stored("MC_YAW_TQ_CUTOFF", _R, 2.0, 0.0, 10.0, "yaw torque low pass, Hz"),
    # Land detector (multicopter)
    _stored("LNDMC_TRIG_TIME", _R, 1.0, 0.1, 10.0, "land detection trigger time, s"),
    _stored("LNDMC_Z_VEL_MAX", _R, 0.25, -_INF, _INF, "landed: maximum climb rate, m/s"),
    _stored("LNDMC_XY_VEL_MAX", _R, 1.5, -_INF, _INF, "landed: maximum horizontal speed, m/s"),
    _stored("LNDMC_ROT_MAX", _R, 20.0, -_INF, _INF, "landed: maximum rotation, deg/s"),
    _stored("LNDMC_ALT_MAX", _R, -1.0, -1.0, 10000.0, "maximum altitude, m (-1: none)"),
    _stored("LNDMC_ALT_GND", _R, 2.0, -1.0, _INF, "ground effect altitude, m"),
    # Commander
    _stored("COM_ARMABLE", _I, 1, -_INF, _INF, "allow arming"),
    _stored("COM_ARM_AUTH_ID", _I, 10, -_INF, _INF, "arm authorizer system id"),
    _stored("COM_ARM_AUTH_MET", _I, 0, -_INF, _INF, "arm authorization method"),
    _stored("COM_ARM_AUTH_REQ", _I, 0, -_INF, _INF, "require arm authorization"),
    _stored("COM_ARM_AUTH_TO", _R, 1.0, -_INF, _INF, "arm authorization timeout, s"),
    _stored("COM_ARM_BAT_MIN", _R, -1.0, -1.0, 0.9, "minimum battery to arm (-1: crit)"),
    _stored("COM_ARM_CHK_ESCS", _I, 0, -_INF, _INF, "check ESC telemetry to arm"),
    _stored("COM_ARM_HFLT_CHK", _I, 1, -_INF, _INF, "hardfault file check"),
    _stored("COM_ARM_IMU_ACC", _R, 0.7, 0.1, 1.0, "accelerometer inconsistency, m/s^2"),
    _stored("COM_ARM_IMU_GYR", _R, 0.25, 0.02, 0.3, "gyro inconsistency, rad/s"),
    _stored("COM_ARM_MAG_ANG", _I, 60, 3, 180, "magnetometer inconsistency, deg"),
    _stored("COM_ARM_MAG_STR", _I, 2, -_INF, _INF, "mag strength check: 2 warning only"),
    _stored("COM_ARM_MIS_REQ", _I, 0, -_INF, _INF, "require a valid mission to arm"),
    _stored("COM_ARM_ODID", _I, 0, -_INF, _INF, "Open Drone ID check"),
    _stored("COM_ARM_ON_BOOT", _I, 0, -_INF, _INF, "arm automatically on boot"),
    _stored("COM_ARM_SWISBTN", _I, 0, -_INF, _INF, "arm switch is a button"),
    _stored("COM_ARM_TRAFF", _I, 0, -_INF, _INF, "traffic avoidance system check"),
    _stored("COM_ARM_WO_GPS", _I, 1, -_INF, _INF, "arming without GNSS: 1 allow, warn"),
    _stored("COM_CC_TEMP_WARN", _R, 80.0, -1.0, 127.0, "companion temperature warning, C"),
    _stored("COM_CPU_MAX", _R, 95.0, -1.0, 100.0, "maximum CPU load to arm, %"),
    _stored("COM_DLL_EXCEPT", _I, 0, 0, 31, "modes without data link loss failsafe"),
    _stored("COM_FLIGHT_UUID", _I, 0, 0, _INF, "next flight UUID"),
    _stored("COM_FLTMODE_BOOT", _I, 4, -_INF, _INF, "flight mode on boot: 4 Hold"),
    _stored("COM_FLTT_LOW_ACT", _I, 0, -_INF, _INF, "remaining flight time low action"),
    _stored("COM_FLT_TIME_MAX", _I, -1, -1, _INF, "maximum flight time, s (-1: off)"),
    _stored("COM_FORCE_SAFETY", _I, 0, -_INF, _INF, "force safety on disarm"),
    _stored("COM_GNSSLOSS_ACT", _I, 0, -_INF, _INF, "GNSS loss action: 0 warning"),
    _stored("COM_HOME_EN", _I, 1, -_INF, _INF, "set home position automatically"),
    _stored("COM_HOME_IN_AIR", _I, 0, -_INF, _INF, "allow setting home after takeoff"),
    _stored("COM_MODE0_HASH", _I, 0, -_INF, _INF, "external mode identifier 0"),
    _stored("COM_MODE1_HASH", _I, 0, -_INF, _INF, "external mode identifier 1"),
    _stored("COM_MODE2_HASH", _I, 0, -_INF, _INF, "external mode identifier 2"),
    _stored("COM_MODE3_HASH", _I, 0, -_INF, _INF, "external mode identifier 3"),
    _stored("COM_MODE4_HASH", _I, 0, -_INF, _INF, "external mode identifier 4"),
    _stored("COM_MODE5_HASH", _I, 0, -_INF, _INF, "external mode identifier 5"),
    _stored("COM_MODE6_HASH", _I, 0, -_INF, _INF, "external mode identifier 6"),
    _stored("COM_MODE7_HASH", _I, 0, -_INF, _INF, "external mode identifier 7"),
    _stored("COM_MODE_ARM_CHK", _I, 0, -_INF, _INF, "external mode registration armed"),
    _stored("COM_PARACHUTE", _I, 0, -_INF, _INF, "parachute requirement"),
    _stored("COM_POS_FS_EPH", _R, 5.0, -1.0, 400.0, "position error failsafe, m"),
    _stored("COM_POS_LOW_ACT", _I, 3, -_INF, _INF, "low position accuracy action"),
    _stored("COM_POS_LOW_EPH", _R, -1.0, -1.0, 1000.0, "low position accuracy threshold, m"),
    _stored("COM_POWER_COUNT", _I, 1, 0, 4, "redundant power modules required"),
    _stored("COM_PREARM_MODE", _I, 0, -_INF, _INF, "condition to enter prearmed"),
    _stored("COM_QC_ACT", _I, 0, -_INF, _INF, "action after a quadchute"),
    _stored("COM_RAM_MAX", _R, 95.0, -1.0, 100.0, "maximum RAM usage, %"),
    _stored("COM_SPOOLUP_TIME", _R, 1.0, 0.0, 30.0, "delay after arming, s"),
    _stored("COM_THROW_EN", _I, 0, -_INF, _INF, "throw-start"),
    _stored("COM_THROW_SPEED", _R, 5.0, 0.0, _INF, "throw-start minimum speed, m/s"),
    _stored("COM_VEL_FS_EVH", _R, 1.0, 0.0, _INF, "velocity error failsafe, m/s"),
    _stored("COM_WIND_MAX", _R, -1.0, -1.0, _INF, "high wind failsafe, m/s"),
    _stored("COM_WIND_MAX_ACT", _I, 0, -_INF, _INF, "high wind failsafe action"),
    _stored("COM_WIND_WARN", _R, -1.0, -1.0, _INF, "wind speed warning, m/s"),
    # Circuit breakers
    _stored("CBRK_BUZZER", _I, 0, 0, 782097, "782097: no buzzer"),
    _stored("CBRK_IO_SAFETY", _I, 22027, 0, 22027, "22027: no IO safety"),
    _stored("CBRK_SUPPLY_CHK", _I, 0, 0, 894281, "894281: no power supply check"),
    _stored("CBRK_USB_CHK", _I, 197848, 0, 197848, "197848: no USB link check"),
    _stored("CBRK_VTOLARMING", _I, 0, 0, 159753, "159753: VTOL arming in FW mode"),
    # Camera capture and trigger
    _stored("CAM_CAP_DELAY", _R, 0.0, 0.0, 100.0, "camera strobe delay, ms"),
    _stored("CAM_CAP_EDGE", _I, 0, -_INF, _INF, "capture edge: 0 falling"),
    _stored("CAM_CAP_FBACK", _I, 0, -_INF, _INF, "camera capture feedback"),
    _stored("CAM_CAP_MODE", _I, 0, -_INF, _INF, "capture timestamping mode"),
    _stored("CAM_CAP_REPORT", _I, 1, -_INF, _INF, "report captures to the GCS"),
    _stored("TRIG_ACT_TIME", _R, 40.0, 0.1, 3000.0, "trigger activation time, ms"),
    _stored("TRIG_DISTANCE", _R, 25.0, 0.0, _INF, "trigger distance, m"),
    _stored("TRIG_INTERFACE", _I, 4, -_INF, _INF, "trigger interface: 4 generic PWM"),
    _stored("TRIG_INTERVAL", _R, 40.0, 4.0, 10000.0, "trigger interval, ms"),
    _stored("TRIG_MIN_INTERVA", _R, 1.0, 1.0, 10000.0, "minimum trigger interval, ms"),
    _stored("TRIG_MODE", _I, 0, 0, 4, "trigger mode: 0 disabled"),
    _stored("TRIG_POLARITY", _I, 0, 0, 1, "trigger polarity: 0 active low"),
    _stored("TRIG_PWM_NEUTRAL", _I, 1500, 1000, 2000, "PWM neutral on trigger pin, us"),
    _stored("TRIG_PWM_SHOOT", _I, 1900, 1000, 2000, "PWM to trigger a shot, us"),
    # EKF2 (estimator)
    _stored("EKF2_DELAY_MAX", _R, 200.0, 0.0, 1000.0, "maximum aiding sensor delay, ms"),
    _stored("EKF2_DRAG_CTRL", _I, 0, -_INF, _INF, "multirotor wind estimation"),
    _stored("EKF2_DRAG_NOISE", _R, 2.5, 0.5, 10.0, "drag force noise variance"),
    _stored("EKF2_EAS_NOISE", _R, 1.4, 0.5, 5.0, "airspeed measurement noise, m/s"),
    _stored("EKF2_EN", _I, 1, -_INF, _INF, "EKF2 enable"),
    _stored("EKF2_EVA_NOISE", _R, 0.1, 0.05, _INF, "vision angle noise, rad"),
    _stored("EKF2_EVP_GATE", _R, 5.0, 1.0, _INF, "vision position gate, SD"),
    _stored("EKF2_EVP_NOISE", _R, 0.1, 0.01, _INF, "vision position noise, m"),
    _stored("EKF2_EVV_GATE", _R, 3.0, 1.0, _INF, "vision velocity gate, SD"),
    _stored("EKF2_EVV_NOISE", _R, 0.1, 0.01, _INF, "vision velocity noise, m/s"),
    _stored("EKF2_EV_CTRL", _I, 0, 0, 15, "external vision aiding bitmask"),
    _stored("EKF2_EV_DELAY", _R, 0.0, 0.0, 300.0, "vision delay, ms"),
    _stored("EKF2_EV_NOISE_MD", _I, 0, -_INF, _INF, "vision noise mode"),
    _stored("EKF2_EV_POS_X", _R, 0.0, -_INF, _INF, "vision sensor x offset, m"),
    _stored("EKF2_EV_POS_Y", _R, 0.0, -_INF, _INF, "vision sensor y offset, m"),
    _stored("EKF2_EV_POS_Z", _R, 0.0, -_INF, _INF, "vision sensor z offset, m"),
    _stored("EKF2_EV_QMIN", _I, 0, 0, 100, "vision minimum quality"),
    _stored("EKF2_FUSE_BETA", _I, 0, -_INF, _INF, "synthetic sideslip fusion"),
    _stored("EKF2_GBIAS_INIT", _R, 0.1, 0.0, 0.2, "gyro switch-on bias, rad/s"),
    _stored("EKF2_GND_EFF_DZ", _R, 4.0, 0.0, 10.0, "baro ground effect deadzone, m"),
    _stored("EKF2_GND_MAX_HGT", _R, 0.5, 0.0, 5.0, "ground effect zone height, m"),
    _stored("EKF2_GPS_CHECK", _I, 2047, 0, 4095, "GPS checks bitmask"),
    _stored("EKF2_GPS_CTRL", _I, 7, 0, 15, "GNSS aiding bitmask"),
    _stored("EKF2_GPS_MODE", _I, 0, -_INF, _INF, "GNSS fusion reset mode"),
    _stored("EKF2_GPS_P_GATE", _R, 5.0, 1.0, _INF, "GNSS position gate, SD"),
    _stored("EKF2_GPS_P_NOISE", _R, 0.5, 0.01, 10.0, "GNSS position noise, m"),
    _stored("EKF2_GPS_V_GATE", _R, 5.0, 1.0, _INF, "GNSS velocity gate, SD"),
    _stored("EKF2_GPS_V_NOISE", _R, 0.3, 0.01, 5.0, "GNSS velocity noise, m/s"),
    _stored("EKF2_GPS_YAW_OFF", _R, 0.0, 0.0, 360.0, "dual antenna heading offset, deg"),
    _stored("EKF2_GRAV_NOISE", _R, 1.0, 0.1, 10.0, "gravity observation noise, g0"),
    _stored("EKF2_GSF_TAS", _R, 15.0, 0.0, 100.0, "EKF-GSF default airspeed, m/s"),
    _stored("EKF2_GYR_B_LIM", _R, 0.15, 0.0, 0.4, "gyro bias limit, rad/s"),
    _stored("EKF2_GYR_B_NOISE", _R, 0.001, 0.0, 0.01, "gyro bias process noise"),
    _stored("EKF2_GYR_NOISE", _R, 0.015, 0.0001, 0.1, "gyro noise, rad/s"),
    _stored("EKF2_HDG_GATE", _R, 2.6, 1.0, _INF, "heading gate, SD"),
    _stored("EKF2_HEAD_NOISE", _R, 0.3, 0.01, 1.0, "magnetic heading noise, rad"),
    _stored("EKF2_RNG_A_HMAX", _R, 5.0, 1.0, 10.0, "range aid maximum height, m"),
    _stored("EKF2_RNG_A_VMAX", _R, 1.0, 0.1, 2.0, "range aid maximum speed, m/s"),
    _stored("EKF2_RNG_CTRL", _I, 1, -_INF, _INF, "range aiding: 1 conditional"),
    _stored("EKF2_RNG_DELAY", _R, 5.0, 0.0, 300.0, "range finder delay, ms"),
    _stored("EKF2_RNG_FOG", _R, 3.0, 0.0, 20.0, "range finder fog distance, m"),
    _stored("EKF2_RNG_GATE", _R, 5.0, 1.0, _INF, "range finder gate, SD"),
    _stored("EKF2_RNG_K_GATE", _R, 1.0, 0.1, 5.0, "range kinematic consistency gate"),
    _stored("EKF2_RNG_NOISE", _R, 0.1, 0.01, _INF, "range finder noise, m"),
    _stored("EKF2_RNG_PITCH", _R, 0.0, -0.75, 0.75, "range sensor pitch offset, rad"),
    _stored("EKF2_RNG_POS_X", _R, 0.0, -_INF, _INF, "range finder x offset, m"),
    _stored("EKF2_RNG_POS_Y", _R, 0.0, -_INF, _INF, "range finder y offset, m"),
    _stored("EKF2_RNG_POS_Z", _R, 0.0, -_INF, _INF, "range finder z offset, m"),
    _stored("EKF2_RNG_QLTY_T", _R, 1.0, 0.1, 5.0, "range validity period, s"),
    _stored("EKF2_RNG_SFE", _R, 0.05, 0.0, 0.2, "range noise scaler, m/m"),
    _stored("EKF2_SEL_ERR_RED", _R, 0.2, -_INF, _INF, "selector error reduce threshold"),
    _stored("EKF2_SEL_IMU_ACC", _R, 1.0, -_INF, _INF, "selector acceleration threshold"),
    _stored("EKF2_SEL_IMU_ANG", _R, 15.0, -_INF, _INF, "selector angular threshold, deg"),
    _stored("EKF2_SEL_IMU_RAT", _R, 7.0, -_INF, _INF, "selector rate threshold, deg/s"),
    _stored("EKF2_SEL_IMU_VEL", _R, 2.0, -_INF, _INF, "selector velocity threshold, m/s"),
    _stored("EKF2_SENS_EN", _I, 8191, 0, 8191, "sensor fusion enable bitmask"),
    _stored("EKF2_SYNT_MAG_Z", _I, 0, -_INF, _INF, "synthetic magnetometer Z"),
    _stored("EKF2_TAS_GATE", _R, 5.0, 1.0, _INF, "airspeed gate, SD"),
    _stored("EKF2_TAU_POS", _R, 0.25, 0.1, 1.0, "output predictor position tau, s"),
    _stored("EKF2_TAU_VEL", _R, 0.25, -_INF, 1.0, "output predictor velocity tau, s"),
    _stored("EKF2_TERR_GRAD", _R, 0.5, 0.0, _INF, "terrain gradient, m/m"),
    _stored("EKF2_TERR_NOISE", _R, 5.0, 0.5, _INF, "terrain process noise, m/s"),
    _stored("EKF2_VEL_LIM", _R, 100.0, -_INF, 299792458.0, "velocity limit, m/s"),
    _stored("EKF2_WIND_NSD", _R, 0.05, 0.0, 1.0, "wind process noise"),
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
