"""PX4-like commander: arming, flight modes, offboard rules, failsafes, land detector.

Pure state machine: time comes in as ``now`` (simulation seconds); each call
that a MAVLink command maps to returns a MAV_RESULT. The commander decides
*what* the controllers should track; ``demand()`` turns the current mode into
a trajectory, attitude or rates setpoint (or motors idle / off).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from protocol.mavlink import mavlink
from protocol.px4 import AutoSubMode, FlightMode, MainMode, PosctlSubMode

from .control import AttitudeSetpoint, RatesSetpoint, TrajectorySetpoint, land_descent_speed
from .dynamics import RigidBodyState
from .failures import Failures
from .follow import FollowTarget
from .geofence import Geofence
from .manual import ManualFlight, Sticks
from .mission import MissionRunner
from .orbit import Orbit
from .params import ParamStore
from .rotation import Vec3, q_to_euler

log = logging.getLogger(__name__)

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
TEMPORARILY_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = mavlink.MAV_RESULT_DENIED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
FAILED = mavlink.MAV_RESULT_FAILED

FORCE_DISARM_MAGIC = 21196

NAN = math.nan


class LandedState:
    """MAV_LANDED_STATE values."""

    ON_GROUND = mavlink.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = mavlink.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = mavlink.MAV_LANDED_STATE_TAKEOFF
    LANDING = mavlink.MAV_LANDED_STATE_LANDING


@dataclass(frozen=True)
class Idle:
    """Armed on the ground: motors at idle, nothing tracked."""


@dataclass(frozen=True)
class MotorsOff:
    """Disarmed or terminated."""


Demand = TrajectorySetpoint | AttitudeSetpoint | RatesSetpoint | Idle | MotorsOff


@dataclass
class OffboardStream:
    """The offboard signal as PX4's commander sees it: the last setpoint and when it came.

    PX4 (health_and_arming_checks/checks/offboardCheck.cpp) calls the signal present
    while the newest setpoint is younger than COM_OF_LOSS_T and the estimate it needs
    (local position for position setpoints, local velocity for velocity or
    acceleration ones) is valid. There is no rate or stream-age gate: a single
    setpoint just before the switch is enough, as MAVSDK's examples rely on.
    """

    last: float = -math.inf
    setpoint: TrajectorySetpoint | AttitudeSetpoint | RatesSetpoint | None = None

    def receive(self, now: float, sp: TrajectorySetpoint | AttitudeSetpoint | RatesSetpoint):
        self.last = now
        self.setpoint = sp

    def available(
        self, now: float, timeout: float, position_valid: bool = True, velocity_valid: bool = True
    ) -> bool:
        if self.lost(now, timeout) or self.setpoint is None:
            return False
        sp = self.setpoint
        if isinstance(sp, TrajectorySetpoint):
            if any(math.isfinite(c) for c in sp.position) and not position_valid:
                return False
            moving = any(math.isfinite(c) for c in sp.velocity + sp.acceleration)
            if moving and not velocity_valid:
                return False
        return True

    def lost(self, now: float, timeout: float) -> bool:
        return now - self.last > timeout


@dataclass
class Commander:
    """PX4's commander and navigator in one: arming, modes, takeoff/land/RTL, offboard,
    failsafes."""

    params: ParamStore
    armed: bool = False
    mode: FlightMode = FlightMode.HOLD
    failsafe: bool = False
    terminated: bool = False
    landed: bool = True
    home: Vec3 = (0.0, 0.0, 0.0)  # local NED
    home_yaw: float = 0.0
    offboard: OffboardStream = field(default_factory=OffboardStream)
    mission: MissionRunner = field(default_factory=MissionRunner)
    events: list[tuple[int, str]] = field(default_factory=list)
    position_valid: bool = True  # local (horizontal) position estimate; lost without GPS
    velocity_valid: bool = True
    failures: Failures = field(default_factory=Failures)
    sticks: Sticks = field(default_factory=Sticks)
    manual: ManualFlight = field(default_factory=ManualFlight)
    orbit: Orbit = field(default_factory=Orbit)
    follow: FollowTarget = field(default_factory=FollowTarget)
    geofence: Geofence = field(default_factory=Geofence)
    _hold_target: Vec3 = (0.0, 0.0, 0.0)
    _hold_yaw: float = 0.0
    _takeoff_target: Vec3 = (0.0, 0.0, -2.5)
    _rtl_phase: str = "climb"
    _mission_landing: bool = False
    _mission_holding: bool = False
    _land_xy: tuple[float, float] = (0.0, 0.0)
    _landed_since: float = 0.0
    _maybe_landed_since: float | None = None
    _flew_since_arming: bool = False
    _armed_at: float = 0.0
    _last_yaw: float = 0.0
    _now: float = 0.0
    _battery_warned: int = 0
    _tilted_since: float | None = None
    _attitude_failure: bool = False
    _fence_breached: bool = False
    _rc_lost: bool = False
    _fence_tick: int = 0
    _estimate_valid: bool = True

    # ---- events -------------------------------------------------------------
    def say(self, severity: int, text: str) -> None:
        self.events.append((severity, text))
        log.info("%s", text)

    def take_events(self) -> list[tuple[int, str]]:
        out, self.events = self.events, []
        return out

    # ---- commands -----------------------------------------------------------
    def arm(self, state: RigidBodyState, now: float) -> int:
        if self.armed:
            return ACCEPTED
        if self.terminated:
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Arming denied: flight terminated")
            return TEMPORARILY_REJECTED
        if self.mode == FlightMode.OFFBOARD and not self.offboard_available(now):
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Arming denied: no offboard signal")
            return TEMPORARILY_REJECTED
        if self.mode == FlightMode.MISSION and not self.mission.valid:
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Arming denied: no valid mission")
            return TEMPORARILY_REJECTED
        if self.mode in _MANUAL_MODES and not self.manual_control_present(now):
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Arming denied: manual control lost")
            return TEMPORARILY_REJECTED
        if self.mode not in (
            FlightMode.HOLD,
            FlightMode.TAKEOFF,
            FlightMode.OFFBOARD,
            FlightMode.MISSION,
            *_MANUAL_MODES,
        ):
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Arming denied: not in a mode that arms")
            return TEMPORARILY_REJECTED
        self.armed = True
        self._armed_at = now
        self._landed_since = now
        self._flew_since_arming = False
        self.home = state.position
        self.home_yaw = self._yaw(state)
        self._hold_target = state.position
        self._hold_yaw = self.home_yaw
        self.manual.reset(state.position, self.home_yaw)
        if self.mode == FlightMode.MISSION:
            self._start_mission(state)
        self.say(mavlink.MAV_SEVERITY_INFO, "Armed by external command")
        return ACCEPTED

    def disarm(self, force: bool, now: float) -> int:
        if not self.armed:
            return ACCEPTED
        if not self.landed and not force:
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Disarming denied: not landed")
            return TEMPORARILY_REJECTED
        self._disarm("Disarmed by external command")
        return ACCEPTED

    def _disarm(self, why: str) -> None:
        self.armed = False
        self.failsafe = False
        self.mode = FlightMode.HOLD
        self.say(mavlink.MAV_SEVERITY_INFO, why)

    def takeoff(
        self, state: RigidBodyState, now: float, altitude_amsl: float, origin_alt: float
    ) -> int:
        if not self.armed:
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Takeoff denied: disarmed")
            return TEMPORARILY_REJECTED
        if not self._position_ok("Takeoff"):
            return TEMPORARILY_REJECTED
        if math.isfinite(altitude_amsl):
            up = altitude_amsl - (origin_alt - self.home[2])
        else:
            up = self.params["MIS_TAKEOFF_ALT"]
        if not 0.0 < up < 10000.0:
            return DENIED
        x, y, _ = state.position
        self._takeoff_target = (x, y, self.home[2] - up)
        self._hold_yaw = self._yaw(state)
        self._set_mode(FlightMode.TAKEOFF, now, state)
        return ACCEPTED

    def land(self, state: RigidBodyState, now: float) -> int:
        if not self.armed:
            return TEMPORARILY_REJECTED
        self._set_mode(FlightMode.LAND, now, state)
        return ACCEPTED

    def return_to_launch(self, state: RigidBodyState, now: float) -> int:
        if not self.armed or self.landed or not self._position_ok("Return"):
            return TEMPORARILY_REJECTED
        self._set_mode(FlightMode.RTL, now, state)
        return ACCEPTED

    def reposition(self, state: RigidBodyState, now: float, target: Vec3, yaw: float) -> int:
        if not self.armed or self.landed or not self._position_ok("Reposition"):
            return TEMPORARILY_REJECTED
        self._set_mode(FlightMode.HOLD, now, state)
        self._hold_target = target
        if math.isfinite(yaw):
            self._hold_yaw = yaw
        return ACCEPTED

    def set_mode(self, main: int, sub: int, state: RigidBodyState, now: float) -> int:
        """DO_SET_MODE with PX4 custom main/sub mode."""
        if main == MainMode.AUTO:
            wanted = {
                int(AutoSubMode.LOITER): FlightMode.HOLD,
                int(AutoSubMode.TAKEOFF): FlightMode.TAKEOFF,
                int(AutoSubMode.LAND): FlightMode.LAND,
                int(AutoSubMode.RTL): FlightMode.RTL,
            }.get(sub)
            if sub == AutoSubMode.MISSION:
                # As with Offboard, PX4 keeps the choice while disarmed; arming checks it.
                if self.armed and not self.mission.valid:
                    self.say(mavlink.MAV_SEVERITY_CRITICAL, "Mission rejected: no mission")
                    return TEMPORARILY_REJECTED
                self._set_mode(FlightMode.MISSION, now, state)
                return ACCEPTED
            if sub == AutoSubMode.FOLLOW_TARGET:
                if not self.armed or self.landed:
                    self.say(mavlink.MAV_SEVERITY_CRITICAL, "Follow Me denied: not flying")
                    return TEMPORARILY_REJECTED
                if not self._position_ok("Follow Me"):
                    return TEMPORARILY_REJECTED
                self._set_mode(FlightMode.FOLLOW_ME, now, state)
                return ACCEPTED
            if wanted is None:
                return DENIED
            if wanted == FlightMode.HOLD and not self._position_ok("Hold"):
                return TEMPORARILY_REJECTED
            if wanted == FlightMode.TAKEOFF:
                return self.takeoff(state, now, NAN, 0.0)
            if wanted == FlightMode.RTL:
                return self.return_to_launch(state, now)
            if wanted == FlightMode.LAND and not self.armed:
                return TEMPORARILY_REJECTED
            self._set_mode(wanted, now, state)
            return ACCEPTED
        if main == MainMode.OFFBOARD:
            # PX4 (UserModeIntention::change) always takes a mode change while disarmed and
            # keeps it as the user's intent; arming then checks the signal. Armed, the
            # offboard signal must be present now.
            if self.armed and not self.offboard_available(now):
                self.say(
                    mavlink.MAV_SEVERITY_CRITICAL,
                    "Switching to Offboard denied: no offboard signal",
                )
                return TEMPORARILY_REJECTED
            self._set_mode(FlightMode.OFFBOARD, now, state)
            return ACCEPTED
        if main == MainMode.POSCTL and sub == PosctlSubMode.ORBIT:
            # Orbit chosen as a mode: PX4 circles the current position with what it has
            # (the last DO_ORBIT's radius and speed, 1 m and 1 m/s at first).
            return self.do_orbit(state, now, (NAN,) * 7, None, NAN)
        if main in (MainMode.ALTCTL, MainMode.POSCTL, MainMode.STABILIZED):
            # PX4's manual modes need a manual control signal (RC or, with COM_RC_IN_MODE,
            # a GCS joystick); Position also a local position estimate.
            if not self.manual_control_present(now):
                self.say(mavlink.MAV_SEVERITY_CRITICAL, "Mode denied: no manual control input")
                return TEMPORARILY_REJECTED
            wanted = {
                MainMode.ALTCTL: FlightMode.ALTCTL,
                MainMode.POSCTL: FlightMode.POSCTL,
                MainMode.STABILIZED: FlightMode.STABILIZED,
            }[MainMode(main)]
            if wanted == FlightMode.POSCTL and not self._position_ok("Position"):
                return TEMPORARILY_REJECTED
            self._set_mode(wanted, now, state)
            return ACCEPTED
        if main in (MainMode.MANUAL, MainMode.ACRO):
            # Rate-only modes of PX4 that the emulator does not fly.
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Mode denied: not supported")
            return TEMPORARILY_REJECTED
        return DENIED

    def set_base_mode(self, base: int, state: RigidBodyState, now: float) -> int:
        """DO_SET_MODE without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED: PX4's commander reads the
        base mode flags (AUTO: Mission; MANUAL_INPUT with GUIDED: Position, with STABILIZE:
        Stabilized, else Manual). MAVProxy's numeric ``mode 4`` sends this."""
        if base & mavlink.MAV_MODE_FLAG_AUTO_ENABLED:
            return self.set_mode(MainMode.AUTO, AutoSubMode.MISSION, state, now)
        if base & mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED:
            if base & mavlink.MAV_MODE_FLAG_GUIDED_ENABLED:
                return self.set_mode(MainMode.POSCTL, 0, state, now)
            if base & mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED:
                return self.set_mode(MainMode.STABILIZED, 0, state, now)
            return self.set_mode(MainMode.MANUAL, 0, state, now)
        return DENIED

    def do_orbit(
        self,
        state: RigidBodyState,
        now: float,
        p: tuple,
        center: tuple[float, float] | None,
        z: float,
    ) -> int:
        """MAV_CMD_DO_ORBIT (p: the command's params; centre and z already local)."""
        if not self.armed or self.landed:
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Orbit denied: not flying")
            return TEMPORARILY_REJECTED
        if not self._position_ok("Orbit"):
            return TEMPORARILY_REJECTED
        if math.isfinite(p[0]) and abs(p[0]) > self.params["MC_ORBIT_RAD_MAX"]:
            return DENIED
        active = self.mode == FlightMode.ORBIT
        self.orbit.configure(p, center, z, state.position, self._yaw(state), self.params, active)
        self._set_mode(FlightMode.ORBIT, now, state)
        return ACCEPTED

    def inject_failure(self, unit: float, kind: float, instance: float, now: float) -> int:
        """MAV_CMD_INJECT_FAILURE, behind SYS_FAILURE_EN as in PX4."""
        if self.params["SYS_FAILURE_EN"] < 1:
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Failure injection disabled")
            return DENIED
        result, text = self.failures.inject(unit, kind, instance, now)
        if text:
            self.say(mavlink.MAV_SEVERITY_WARNING, text)
        return result

    def manual_input(self, now: float, x: int, y: int, z: int, r: int) -> bool:
        """A MANUAL_CONTROL; False when COM_RC_IN_MODE says joysticks do not count."""
        if int(self.params["COM_RC_IN_MODE"]) in (0, 4):
            return False
        if self._rc_lost:
            self._rc_lost = False
            self.say(mavlink.MAV_SEVERITY_INFO, "Manual control regained")
        self.sticks.receive(now, x, y, z, r)
        return True

    def manual_control_present(self, now: float) -> bool:
        return self.sticks.ever and self.sticks.present(now, self.params["COM_RC_LOSS_T"])

    def _position_ok(self, what: str) -> bool:
        if self.position_valid:
            return True
        self.say(mavlink.MAV_SEVERITY_CRITICAL, f"{what} denied: no local position")
        return False

    def terminate(self) -> int:
        self.terminated = True
        self.armed = False
        self.say(mavlink.MAV_SEVERITY_EMERGENCY, "Flight termination active")
        return ACCEPTED

    def crash(self, why: str) -> None:
        """A collision stopped the motors, like a real crash."""
        self.terminated = True
        self.armed = False
        self.say(mavlink.MAV_SEVERITY_CRITICAL, why)

    def offboard_available(self, now: float) -> bool:
        """PX4's offboard mode requirement: a recent setpoint of a kind the estimate supports."""
        return self.offboard.available(
            now, self.params["COM_OF_LOSS_T"], self.position_valid, self.velocity_valid
        )

    # ---- mode bookkeeping --------------------------------------------------
    def _set_mode(self, mode: FlightMode, now: float, state: RigidBodyState) -> None:
        if mode in _MANUAL_MODES and mode != self.mode:
            self.manual.reset(state.position, self._yaw(state))
        if mode == FlightMode.HOLD:
            self._hold_target = state.position
            self._hold_yaw = self._yaw(state)
        elif mode == FlightMode.LAND:
            self._land_xy = (state.position[0], state.position[1])
            self._hold_yaw = self._yaw(state)
        elif mode == FlightMode.MISSION and mode != self.mode and self.armed:
            self._start_mission(state)
        elif mode == FlightMode.RTL:
            self._rtl_phase = "climb"
            self._hold_yaw = self._yaw(state)
            self._hold_target = state.position
        if mode != self.mode:
            self.say(mavlink.MAV_SEVERITY_INFO, f"Mode: {_MODE_NAMES.get(mode, mode.name)}")
        self.mode = mode
        if mode != FlightMode.OFFBOARD:
            self.failsafe = self.failsafe and mode in (
                FlightMode.RTL,
                FlightMode.LAND,
                FlightMode.HOLD,
            )
        self._rc_lost = self._rc_lost and not self.manual_control_present(now)

    def _start_mission(self, state: RigidBodyState) -> None:
        self._mission_landing = False
        self._mission_holding = False
        self.mission.start(state.position, self._yaw(state), self.landed)

    def _yaw(self, state: RigidBodyState) -> float:
        w, x, y, z = state.attitude
        return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))

    # ---- periodic update ----------------------------------------------------
    def update(self, now: float, state: RigidBodyState, thrust_cmd: float) -> None:
        """Land detector, auto-disarm, offboard loss and battery failsafes."""
        self._now = now
        self._update_land_detector(now, state, thrust_cmd)
        self._update_estimate(now, state)
        self._failure_detector(now, state)
        self._check_manual_control(now, state)
        self._fence_tick = (self._fence_tick + 1) % 25  # at 10 Hz, like PX4's navigator
        if self.armed and not self.landed and self._fence_tick == 0:
            self._check_geofence(now, state)
        if self.armed and self.landed:
            if self.mode == FlightMode.MISSION and self._mission_landing:
                self.mission.landed(state.position)
            if self.mode == FlightMode.LAND or (
                self.mode == FlightMode.RTL and self._rtl_phase == "land"
            ):
                limit = self.params["COM_DISARM_LAND"]
            elif self._flew_since_arming:
                limit = self.params["COM_DISARM_LAND"]
            else:
                limit = self.params["COM_DISARM_PRFLT"]
            if limit > 0 and now - self._landed_since >= limit:
                self._disarm(
                    "Disarmed by auto disarm"
                    if self._flew_since_arming
                    else "Disarmed by auto preflight disarming"
                )
        if self.armed and self.mode == FlightMode.OFFBOARD:
            if self.offboard.lost(now, self.params["COM_OF_LOSS_T"]):
                self._offboard_lost(now, state)

    def _update_land_detector(self, now: float, state: RigidBodyState, thrust_cmd: float) -> None:
        hover = self.params["MPC_THR_HOVER"]
        near_ground = state.position[2] > -0.05 and abs(state.velocity[2]) < 0.2
        low_thrust = thrust_cmd < 0.7 * hover or not self.armed
        if near_ground and low_thrust:
            if self._maybe_landed_since is None:
                self._maybe_landed_since = now
            if not self.landed and now - self._maybe_landed_since >= 0.3:
                self.landed = True
                self._landed_since = now
                self.say(mavlink.MAV_SEVERITY_INFO, "Landing detected")
        else:
            self._maybe_landed_since = None
            if self.landed and (state.position[2] < -0.1 or not near_ground):
                self.landed = False
                self._flew_since_arming = True
                if self.armed:
                    self.say(mavlink.MAV_SEVERITY_INFO, "Takeoff detected")

    # ---- failure handling -----------------------------------------------------
    def _update_estimate(self, now: float, state: RigidBodyState) -> None:
        """Without GPS the horizontal estimate dead-reckons for EKF2_NOAID_TOUT, then goes;
        modes that need it fail over to a descent, as PX4's failsafe does without RC."""
        valid = self.failures.local_position_valid(now, self.params["EKF2_NOAID_TOUT"] * 1e-6)
        if valid == self._estimate_valid:
            return
        self._estimate_valid = valid
        self.position_valid = self.velocity_valid = valid
        if valid:
            self.say(mavlink.MAV_SEVERITY_INFO, "Local position estimate valid again")
            return
        self.say(mavlink.MAV_SEVERITY_CRITICAL, "Local position estimate invalid")
        if not self.armed or self.landed:
            return
        needs = self.mode in _POSITION_MODES or (
            self.mode == FlightMode.OFFBOARD and not self.offboard_available(now)
        )
        if needs:
            self.failsafe = True
            self.say(mavlink.MAV_SEVERITY_CRITICAL, "Failsafe activated: no position, Descend")
            self._set_mode(FlightMode.LAND, now, state)

    def _failure_detector(self, now: float, state: RigidBodyState) -> None:
        """PX4's FailureDetector: roll or pitch beyond FD_FAIL_R / FD_FAIL_P for their
        trigger times. It always says so; it terminates only when CBRK_FLIGHTTERM is not
        121212 (PX4's default keeps the breaker on)."""
        if not self.armed:
            self._tilted_since = None
            return
        roll, pitch, _ = q_to_euler(state.attitude)
        P = self.params
        tilted = abs(roll) > math.radians(P["FD_FAIL_R"]) or abs(pitch) > math.radians(
            P["FD_FAIL_P"]
        )
        if not tilted:
            self._tilted_since = None
            return
        if self._tilted_since is None:
            self._tilted_since = now
        if self._attitude_failure:
            return
        if now - self._tilted_since >= min(P["FD_FAIL_R_TTRI"], P["FD_FAIL_P_TTRI"]):
            self._attitude_failure = True
            self.say(mavlink.MAV_SEVERITY_EMERGENCY, "Critical failure detected: attitude")
            if int(P["CBRK_FLIGHTTERM"]) != 121212:
                self.terminate()

    def _check_manual_control(self, now: float, state: RigidBodyState) -> None:
        """Manual control lost for COM_RC_LOSS_T -> NAV_RCL_ACT (PX4's RC loss failsafe),
        in any mode but those COM_RCL_EXCEPT exempts, once a signal had been there."""
        if self._rc_lost or not self.sticks.ever or not self.armed or self.landed:
            return
        if self.manual_control_present(now):
            return
        exempt = int(self.params["COM_RCL_EXCEPT"])
        mode = self.mode
        if mode in (FlightMode.RTL, FlightMode.LAND) or (
            (exempt & 1 and mode == FlightMode.MISSION)
            or (exempt & 2 and mode == FlightMode.HOLD)
            or (exempt & 4 and mode == FlightMode.OFFBOARD)
        ):
            return
        self._rc_lost = True
        action = int(self.params["NAV_RCL_ACT"])
        if action == 0:
            self.say(mavlink.MAV_SEVERITY_WARNING, "Manual control lost")
            return
        names = {1: "Hold", 2: "Return", 3: "Land", 5: "Terminate", 6: "Disarm"}
        self.failsafe = True
        self.say(
            mavlink.MAV_SEVERITY_CRITICAL,
            f"Failsafe activated: manual control lost, {names.get(action, 'Hold')}",
        )
        self._failsafe_action(action, now, state)

    def _failsafe_action(self, action: int, now: float, state: RigidBodyState) -> None:
        """NAV_RCL_ACT / GF_ACTION-style: 2 Return, 3 Land, 5 Terminate, 6 Disarm, else Hold;
        what needs a position descends without one."""
        if action == 5:
            self.terminate()
        elif action == 6:
            self._disarm("Disarmed by failsafe")
        elif not self.position_valid or action == 3:
            self._set_mode(FlightMode.LAND, now, state)
        elif action == 2:
            self._set_mode(FlightMode.RTL, now, state)
        else:
            self._set_mode(FlightMode.HOLD, now, state)

    def _check_geofence(self, now: float, state: RigidBodyState) -> None:
        why = self.geofence.breach(state.position, state.velocity, self.home, self.params)
        if why is None:
            self._fence_breached = False
            return
        if self._fence_breached:
            return
        self._fence_breached = True
        action = int(self.params["GF_ACTION"])
        names = {0: "", 1: "", 2: ", Hold", 3: ", Return", 4: ", Terminate", 5: ", Land"}
        if action == 0:
            log.info("geofence breached (%s), GF_ACTION 0: nothing done", why)
            return
        self.say(mavlink.MAV_SEVERITY_CRITICAL, f"Geofence: {why}{names.get(action, '')}")
        if action == 1:
            return
        self.failsafe = True
        if action == 4:
            self.terminate()
        elif action == 5 or not self.position_valid:
            self._set_mode(FlightMode.LAND, now, state)
        elif action == 3:
            self._set_mode(FlightMode.RTL, now, state)
        else:
            self._set_mode(FlightMode.HOLD, now, state)

    def _offboard_lost(self, now: float, state: RigidBodyState) -> None:
        action = int(self.params["COM_OBL_RC_ACT"])
        self.failsafe = True
        names = {3: "Return", 4: "Land", 6: "Terminate", 7: "Disarm"}
        self.say(
            mavlink.MAV_SEVERITY_CRITICAL,
            f"Failsafe activated: offboard signal lost, {names.get(action, 'Hold')}",
        )
        if action == 3 and not self.landed:
            self._set_mode(FlightMode.RTL, now, state)
        elif action == 4:
            self._set_mode(FlightMode.LAND, now, state)
        elif action == 6:
            self.terminate()
        elif action == 7:
            self._disarm("Disarmed by failsafe")
        else:
            # 0 Position, 1 Altitude, 2 Stabilized need RC; without it PX4 falls back to Hold.
            self._set_mode(FlightMode.HOLD, now, state)

    def battery_check(self, remaining: float, state: RigidBodyState) -> None:
        P = self.params
        level = (
            3
            if remaining <= P["BAT_EMERGEN_THR"]
            else 2
            if remaining <= P["BAT_CRIT_THR"]
            else 1
            if remaining <= P["BAT_LOW_THR"]
            else 0
        )
        if level <= self._battery_warned:
            return
        self._battery_warned = level
        name = {1: "Low", 2: "Critical", 3: "Emergency"}[level]
        self.say(
            mavlink.MAV_SEVERITY_WARNING if level == 1 else mavlink.MAV_SEVERITY_CRITICAL,
            f"{name} battery level",
        )
        act = int(P["COM_LOW_BAT_ACT"])
        if not self.armed or self.landed or act == 0:
            return
        if level >= 2 or act in (1, 3):
            if act == 2 or level == 3:
                self._set_mode(FlightMode.LAND, self._now, state)
            else:
                self._set_mode(FlightMode.RTL, self._now, state)
            self.failsafe = True

    # ---- what to fly ---------------------------------------------------------
    @property
    def landed_state(self) -> int:
        if self.landed:
            return LandedState.ON_GROUND
        if self.mode == FlightMode.TAKEOFF:
            return LandedState.TAKEOFF
        if (
            self.mode == FlightMode.LAND
            or (self.mode == FlightMode.RTL and self._rtl_phase == "land")
            or (self.mode == FlightMode.MISSION and self._mission_landing)
        ):
            return LandedState.LANDING
        return LandedState.IN_AIR

    def demand(self, state: RigidBodyState) -> tuple[Demand, bool]:
        """(setpoint for the controllers, whether auto-mode cruise limits apply)."""
        if not self.armed:
            return MotorsOff(), False
        mode = self.mode
        if mode == FlightMode.OFFBOARD:
            sp = self.offboard.setpoint
            if isinstance(sp, TrajectorySetpoint) and not math.isfinite(sp.yaw):
                if math.isfinite(sp.yawspeed):
                    self._last_yaw = self._yaw(state)
                sp = TrajectorySetpoint(
                    sp.position,
                    sp.velocity,
                    sp.acceleration,
                    self._offboard_yaw(state, sp),
                    sp.yawspeed,
                )
            elif isinstance(sp, TrajectorySetpoint):
                self._last_yaw = sp.yaw
            return (sp if sp is not None else Idle()), False
        if mode == FlightMode.TAKEOFF:
            tgt = self._takeoff_target
            if state.position[2] - tgt[2] < 0.2 and not self.landed:
                self._hold_target = tgt
                self._set_mode(FlightMode.HOLD, self._now, state)
                self._hold_target = tgt
                return self._hold_setpoint(), True
            climb = min(self.params["MPC_TKO_SPEED"], self.params["MPC_Z_VEL_MAX_UP"])
            dz = tgt[2] - state.position[2]
            vz = max(-climb, min(climb, dz * self.params["MPC_Z_P"]))
            return TrajectorySetpoint(
                (tgt[0], tgt[1], NAN), (NAN, NAN, vz), yaw=self._hold_yaw
            ), True
        if mode == FlightMode.LAND or (mode == FlightMode.RTL and self._rtl_phase == "land"):
            return (Idle() if self.landed else self._land_setpoint(state)), True
        if mode == FlightMode.RTL:
            return self._rtl_setpoint(state), True
        if mode == FlightMode.MISSION:
            return self._mission_setpoint(state)
        if mode == FlightMode.FOLLOW_ME:
            sp = self.follow.setpoint(self._now, state.position, state.velocity,
                                      self._yaw(state), self.home, self.params)  # fmt: skip
            return sp, False
        if mode == FlightMode.ORBIT:
            return self.orbit.setpoint(state.position, self._yaw(state), 1.0 / 250.0), False
        if mode in _MANUAL_MODES:
            return self._manual_setpoint(state)
        # HOLD (and anything else): hold a point; on the ground, idle.
        if self.landed:
            return Idle(), False
        return self._hold_setpoint(), True

    def _mission_setpoint(self, state: RigidBodyState) -> tuple[Demand, bool]:
        kind, sp = self.mission.step(
            state.position, state.velocity, self._now, self.home, self.params
        )
        if kind == "rtl":
            self._set_mode(FlightMode.RTL, self._now, state)
            return self._rtl_setpoint(state), True
        if kind == "land" and sp is not None:
            self._mission_landing = True
            self._land_xy = (sp.position[0], sp.position[1])
            self._hold_yaw = sp.yaw
            return (Idle() if self.landed else self._land_setpoint(state)), True
        if kind == "hold" or sp is None:
            # Mission done (or cleared): PX4 loiters where the last item left it.
            if not self._mission_holding:
                self._mission_holding = True
                self._hold_target, self._hold_yaw = state.position, self._yaw(state)
            return (Idle() if self.landed else self._hold_setpoint()), not self.landed
        self._mission_holding = False
        return sp, True

    def _manual_setpoint(self, state: RigidBodyState) -> tuple[Demand, bool]:
        dt = 1.0 / 250.0
        sticks, p, m = self.sticks, self.params, self.manual
        if self.mode == FlightMode.STABILIZED:
            if self.landed and sticks.throttle <= -0.8:
                return Idle(), False
            return m.stabilized(sticks, p, dt), False
        if self.landed and sticks.throttle <= p["MPC_HOLD_DZ"]:
            # On the ground until the throttle stick asks to climb (PX4's takeoff logic).
            m.reset(state.position, self._yaw(state))
            return Idle(), False
        if self.mode == FlightMode.POSCTL:
            sp = m.position_mode(sticks, state.position, state.velocity, self._yaw(state), p, dt)
        else:
            sp = m.altitude_mode(sticks, state.position, p, dt)
        return sp, False

    def _offboard_yaw(self, state: RigidBodyState, sp: TrajectorySetpoint) -> float:
        if math.isfinite(sp.yawspeed):
            return NAN
        return self._last_yaw

    def _hold_setpoint(self) -> TrajectorySetpoint:
        return TrajectorySetpoint(self._hold_target, yaw=self._hold_yaw)

    def _land_setpoint(self, state: RigidBodyState) -> TrajectorySetpoint:
        height = self.home[2] - state.position[2]
        if not self.position_valid:
            # PX4's Descend: level, no horizontal position control, land speed down.
            return TrajectorySetpoint(
                velocity=(NAN, NAN, self.params["MPC_LAND_SPEED"]),
                acceleration=(0.0, 0.0, NAN),
                yaw=self._hold_yaw,
            )
        return TrajectorySetpoint(
            (self._land_xy[0], self._land_xy[1], NAN),
            (NAN, NAN, land_descent_speed(height, self.params)),
            yaw=self._hold_yaw,
        )

    def _rtl_setpoint(self, state: RigidBodyState) -> TrajectorySetpoint:
        P = self.params
        ret_z = min(self.home[2] - P["RTL_RETURN_ALT"], state.position[2])
        if self._rtl_phase == "climb":
            ret_z = min(self.home[2] - P["RTL_RETURN_ALT"], self._hold_target[2])
            if abs(state.position[2] - ret_z) < 0.3:
                self._rtl_phase = "return"
                self._hold_target = (self.home[0], self.home[1], ret_z)
                self.say(mavlink.MAV_SEVERITY_INFO, "RTL: return at altitude")
            return TrajectorySetpoint(
                (self._hold_target[0], self._hold_target[1], ret_z), yaw=self._hold_yaw
            )
        if self._rtl_phase == "return":
            tx, ty, tz = self._hold_target
            if math.hypot(state.position[0] - tx, state.position[1] - ty) < 0.3:
                self._rtl_phase = "land"
                self._land_xy = (tx, ty)
                self.say(mavlink.MAV_SEVERITY_INFO, "RTL: land")
            return TrajectorySetpoint((tx, ty, tz), yaw=self._hold_yaw)
        return self._land_setpoint(state)


_MODE_NAMES = {
    FlightMode.HOLD: "Hold",
    FlightMode.TAKEOFF: "Takeoff",
    FlightMode.LAND: "Land",
    FlightMode.RTL: "Return",
    FlightMode.OFFBOARD: "Offboard",
    FlightMode.MISSION: "Mission",
    FlightMode.ORBIT: "Orbit",
    FlightMode.FOLLOW_ME: "Follow Me",
    FlightMode.POSCTL: "Position",
    FlightMode.ALTCTL: "Altitude",
    FlightMode.STABILIZED: "Stabilized",
}
_MANUAL_MODES = (FlightMode.POSCTL, FlightMode.ALTCTL, FlightMode.STABILIZED)
# Modes that fly to or hold a horizontal position: without an estimate PX4 leaves them.
_POSITION_MODES = (
    FlightMode.HOLD,
    FlightMode.TAKEOFF,
    FlightMode.MISSION,
    FlightMode.RTL,
    FlightMode.ORBIT,
    FlightMode.POSCTL,
    FlightMode.FOLLOW_ME,
)
