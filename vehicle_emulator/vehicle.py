"""One emulated PX4-like quadrotor, pure and steppable in-process.

Composes the SIH rigid body, the PX4-like controller cascade, the commander
and the battery. No sockets, no clocks: ``step()`` advances simulation time
by one fixed 250 Hz step; the process shell paces it and speaks MAVLink.
"""

from __future__ import annotations

import math

from .battery import Battery
from .commander import Commander, Idle, MotorsOff
from .control import (
    AttitudeController,
    AttitudeSetpoint,
    PositionController,
    RateController,
    RatesSetpoint,
    TrajectorySetpoint,
    mix,
    thrust_to_attitude,
    yaw_of,
)
from .dynamics import STEP_S, AirframeParams, QuadrotorModel, RigidBodyState
from .params import ParamStore
from .rotation import Vec3

POSITION_LOOP_DIVIDER = 5  # position control at 50 Hz, attitude and rates at 250 Hz
IDLE_THROTTLE = 0.05


def airframe_from_params(p: ParamStore) -> AirframeParams:
    return AirframeParams(
        mass=p["SIH_MASS"],
        ixx=p["SIH_IXX"],
        iyy=p["SIH_IYY"],
        izz=p["SIH_IZZ"],
        t_max=p["SIH_T_MAX"],
        q_max=p["SIH_Q_MAX"],
        l_roll=p["SIH_L_ROLL"],
        l_pitch=p["SIH_L_PITCH"],
        kdv=p["SIH_KDV"],
        kdw=p["SIH_KDW"],
        t_tau=p["SIH_T_TAU"],
    )


class VehicleModel:
    """One emulated PX4 vehicle, pure: commander, control cascade, battery and rigid body,
    stepped at 250 Hz with time passed in."""

    def __init__(self, params: ParamStore | None = None) -> None:
        self.params = params or ParamStore()
        self.body = QuadrotorModel(airframe_from_params(self.params))
        self.commander = Commander(self.params)
        self.battery = Battery(
            cells=int(self.params["BAT1_N_CELLS"]), capacity_mah=self.params["BAT1_CAPACITY"]
        )
        self.position_control = PositionController(self.params)
        self.attitude_control = AttitudeController(self.params)
        self.rate_control = RateController(self.params)
        self.now = 0.0
        self.steps = 0
        self.attitude_sp = AttitudeSetpoint((1.0, 0.0, 0.0, 0.0), 0.0)
        self.rates_sp: Vec3 = (0.0, 0.0, 0.0)
        self.thrust_cmd = 0.0
        self._vel_prev: Vec3 = (0.0, 0.0, 0.0)
        self._vel_dot: list[float] = [0.0, 0.0, 0.0]

    @property
    def state(self) -> RigidBodyState:
        return self.body.state

    def set_param(self, name: str, value: float) -> float:
        stored = self.params.set(name, value)
        if name.startswith("SIH_"):
            self.body.params = airframe_from_params(self.params)
        return stored

    # ---- offboard input (already validated and in local NED) -----------------
    def offboard_setpoint(self, sp: TrajectorySetpoint | AttitudeSetpoint | RatesSetpoint) -> None:
        self.commander.offboard.receive(self.now, sp)

    # ---- stepping --------------------------------------------------------------
    def step(self, external_force: Vec3 = (0.0, 0.0, 0.0), dt: float = STEP_S) -> RigidBodyState:
        s = self.body.state
        cmd = self.commander
        demand, cruise = cmd.demand(s)
        landed = cmd.landed
        motors: tuple[float, float, float, float]
        if isinstance(demand, MotorsOff) or cmd.terminated:
            motors = (0.0, 0.0, 0.0, 0.0)
            self._reset_integrators()
            self.thrust_cmd = 0.0
        elif isinstance(demand, Idle):
            motors = (IDLE_THROTTLE,) * 4
            self._reset_integrators()
            self.thrust_cmd = 0.0
            self.attitude_sp = AttitudeSetpoint(s.attitude, 0.0)
        else:
            if isinstance(demand, TrajectorySetpoint):
                if self.steps % POSITION_LOOP_DIVIDER == 0:
                    self._position_step(s, demand, cruise, dt * POSITION_LOOP_DIVIDER)
                self.rates_sp = self.attitude_control.update(s.attitude, self.attitude_sp)
            elif isinstance(demand, AttitudeSetpoint):
                self.attitude_sp = demand
                self.rates_sp = self.attitude_control.update(s.attitude, demand)
            else:
                self.attitude_sp = AttitudeSetpoint(s.attitude, demand.thrust)
                self.rates_sp = demand.rates
            thrust = self.attitude_sp.thrust
            self.thrust_cmd = thrust
            torque = self.rate_control.update(dt, s.rates, self.rates_sp, landed and thrust < 0.2)
            out = mix(torque, thrust)
            self.rate_control.saturated_pos = list(out.saturated_pos)
            self.rate_control.saturated_neg = list(out.saturated_neg)
            motors = out.motors
        if cmd.failures.motors_off:
            # An injected motor failure: that rotor gives no thrust, whatever it is told.
            g = cmd.failures.motor_gains()
            motors = (motors[0] * g[0], motors[1] * g[1], motors[2] * g[2], motors[3] * g[3])
        airborne, impact = not s.on_ground, s.velocity[2]
        new = self.body.step(motors, dt, external_force)
        if airborne and new.on_ground and cmd.armed:
            self._touchdown(impact, new)
        self.battery.step(dt, new.motors, cmd.armed)
        self.now += dt
        self.steps += 1
        cmd.update(self.now, new, self.thrust_cmd)
        if self.steps % 250 == 0:
            cmd.battery_check(self.battery.remaining, new)
        return new

    def _position_step(self, s: RigidBodyState, sp: TrajectorySetpoint, cruise: bool, dt: float):
        alpha = dt / (dt + 1.0 / (2.0 * math.pi * 5.0))
        for i in range(3):
            raw = (s.velocity[i] - self._vel_prev[i]) / dt
            self._vel_dot[i] += alpha * (raw - self._vel_dot[i])
        self._vel_prev = s.velocity
        if self.commander.landed and _wants_ground(sp, s):
            # PX4 keeps integrators at zero while sitting on the ground.
            self.position_control.reset()
        thrust = self.position_control.update(
            dt,
            s.position,
            s.velocity,
            (self._vel_dot[0], self._vel_dot[1], self._vel_dot[2]),
            sp,
            cruise_limit=cruise,
        )
        yaw = sp.yaw if math.isfinite(sp.yaw) else yaw_of(s.attitude)
        att = thrust_to_attitude(thrust, yaw)
        if not math.isfinite(sp.yaw) and math.isfinite(sp.yawspeed):
            att = AttitudeSetpoint(att.attitude, att.thrust, sp.yawspeed)
        self.attitude_sp = att

    def _touchdown(self, impact_speed: float, s: RigidBodyState) -> None:
        """Hitting the ground faster than SIM_CRASH_SPEED or on its side is a crash (an
        emulator rule, like SIM_CRASH_ON_COL for collisions): the motors stop."""
        w, x, y, z = s.attitude
        upright = 1.0 - 2.0 * (x * x + y * y)  # cosine of the tilt
        if self.params["SIM_CRASH_ON_COL"] < 1 or self.commander.terminated:
            return
        if impact_speed > self.params["SIM_CRASH_SPEED"] or upright < 0.5:
            self.commander.crash(
                f"Crash: ground impact {impact_speed:.1f} m/s, tilt "
                f"{math.degrees(math.acos(max(-1.0, min(1.0, upright)))):.0f} deg"
            )

    def _reset_integrators(self) -> None:
        self.position_control.reset()
        self.rate_control.reset()


def _wants_ground(sp: TrajectorySetpoint, s: RigidBodyState) -> bool:
    """True when the setpoint does not ask to climb off the ground."""
    z, vz = sp.position[2], sp.velocity[2]
    climbing = (math.isfinite(z) and z < s.position[2] - 0.05) or (math.isfinite(vz) and vz < 0)
    return not climbing
