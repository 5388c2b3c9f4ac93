"""Rigid-body quadrotor model after PX4's simulation-in-hardware (SIH).

State in the vehicle's local NED frame (origin at its home), body FRD.
Equations (PX4 sih.cpp):
    u      += dt / T_TAU (u_sp - u)                      motor lag
    T_body  = (0, 0, -T_MAX sum u)
    M_body  = (L_R T_MAX (-u0 + u1 + u2 - u3),
               L_P T_MAX ( u0 - u1 + u2 - u3),
               Q_MAX     ( u0 + u1 - u2 - u3))
    v_dot   = g e_z + (R T_body - KDV v + F_ext) / m     (NED)
    w_dot   = I^-1 (M - KDW w - w x I w)
Ground contact at z >= 0 while moving down stops the vehicle, as SIH does.
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.constants import STANDARD_GRAVITY
from protocol.frames import Quat, Vec3, quat_mul, quat_rotate

from .rotation import q_normalized

STEP_S = 1.0 / 250.0


@dataclass(frozen=True)
class AirframeParams:
    """PX4 SIH airframe: mass, inertia, rotor thrust and torque, arm lengths, drag, motor lag."""

    mass: float = 1.0
    ixx: float = 0.025
    iyy: float = 0.025
    izz: float = 0.030
    t_max: float = 5.0
    q_max: float = 0.1
    l_roll: float = 0.2
    l_pitch: float = 0.2
    kdv: float = 1.0
    kdw: float = 0.025
    t_tau: float = 0.05



@dataclass
class RigidBodyState:
    """The rigid body's state in its local NED frame (origin at home), body FRD."""

    position: Vec3 = (0.0, 0.0, 0.0)  # NED, m, relative to home
    velocity: Vec3 = (0.0, 0.0, 0.0)  # NED, m/s
    attitude: Quat = (1.0, 0.0, 0.0, 0.0)  # body FRD -> NED
    rates: Vec3 = (0.0, 0.0, 0.0)  # body, rad/s
    motors: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # 0..1
    acceleration: Vec3 = (0.0, 0.0, 0.0)  # NED, last step, m/s^2 (for telemetry)
    on_ground: bool = True


class QuadrotorModel:
    """Steps one quadrotor. Pure: no clock, no I/O; time is passed as dt."""

    def __init__(self, params: AirframeParams | None = None, ground_z: float = 0.0) -> None:
        self.params = params or AirframeParams()
        self.state = RigidBodyState()
        self.ground_z = ground_z

    def step(
        self,
        motor_commands: tuple[float, float, float, float],
        dt: float = STEP_S,
        external_force: Vec3 = (0.0, 0.0, 0.0),
    ) -> RigidBodyState:
        p = self.params
        s = self.state
        # Motor lag (first order), commands clamped to [0, 1].
        k = dt / p.t_tau if p.t_tau > 0.0 else 1.0
        k = min(k, 1.0)
        u = tuple(
            ui + k * ((0.0 if c < 0.0 else 1.0 if c > 1.0 else c) - ui)
            for ui, c in zip(s.motors, motor_commands, strict=True)
        )
        u0, u1, u2, u3 = u
        thrust = p.t_max * (u0 + u1 + u2 + u3)
        mx = p.l_roll * p.t_max * (-u0 + u1 + u2 - u3)
        my = p.l_pitch * p.t_max * (u0 - u1 + u2 - u3)
        mz = p.q_max * (u0 + u1 - u2 - u3)

        # Translational dynamics (NED).
        f_thrust = quat_rotate(s.attitude, (0.0, 0.0, -thrust))
        vx, vy, vz = s.velocity
        inv_m = 1.0 / p.mass
        ax = (f_thrust[0] - p.kdv * vx + external_force[0]) * inv_m
        ay = (f_thrust[1] - p.kdv * vy + external_force[1]) * inv_m
        az = STANDARD_GRAVITY + (f_thrust[2] - p.kdv * vz + external_force[2]) * inv_m

        # Rotational dynamics (body).
        wx, wy, wz = s.rates
        hx, hy, hz = p.ixx * wx, p.iyy * wy, p.izz * wz
        gx = wy * hz - wz * hy
        gy = wz * hx - wx * hz
        gz = wx * hy - wy * hx
        dwx = (mx - p.kdw * wx - gx) / p.ixx
        dwy = (my - p.kdw * wy - gy) / p.iyy
        dwz = (mz - p.kdw * wz - gz) / p.izz

        # Semi-implicit Euler: velocities first, then positions with the new velocities.
        vx, vy, vz = vx + ax * dt, vy + ay * dt, vz + az * dt
        wx, wy, wz = wx + dwx * dt, wy + dwy * dt, wz + dwz * dt
        px, py, pz = s.position
        px, py, pz = px + vx * dt, py + vy * dt, pz + vz * dt
        dq = quat_mul(s.attitude, (0.0, 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt))
        qw, qx, qy, qz = (a + b for a, b in zip(s.attitude, dq, strict=True))
        q = q_normalized((qw, qx, qy, qz))

        on_ground = False
        if pz >= self.ground_z and vz >= 0.0:
            # Ground contact: the ground takes the load, as SIH does.
            pz = self.ground_z
            vx = vy = vz = 0.0
            wx = wy = wz = 0.0
            ax = ay = az = 0.0
            on_ground = True

        self.state = RigidBodyState(
            position=(px, py, pz),
            velocity=(vx, vy, vz),
            attitude=q,
            rates=(wx, wy, wz),
            motors=(u0, u1, u2, u3),
            acceleration=(ax, ay, az),
            on_ground=on_ground,
        )
        return self.state
