"""One GCS control tick of the hunt: picture + hunters -> strategy -> vehicle commands.

Pure (no I/O, time passed in). In position mode each hunter gets its
strategy setpoint (position + velocity + acceleration feed-forward, yaw);
the vehicle's own controller closes the loop. In attitude mode the GCS's
cascade PI (paper eq. 14-16) closes it and each hunter gets an attitude
quaternion (NED/FRD, as SET_ATTITUDE_TARGET carries it) and a collective
thrust. A hunter whose link is lost stays in the strategy's picture at its
last known state, so the others keep their vertices, but gets no command.

Feed-forward (:class:`VehicleFeedForward`, for a strategy that asks for it with a
``feedforward`` attribute; the baselines do not): the trajectory's acceleration is what the
vehicle should *do*, not what its controller must be told. The vehicle has linear drag
(SIH_KDV / SIH_MASS = 1/s: at 4 m/s it loses 4 m/s^2), PX4's velocity loop subtracts
``MPC_XY_VEL_D_ACC`` times the measured acceleration, and PX4 maps a horizontal
acceleration to a tilt against ``g`` alone (so an acceleration with a vertical part
comes out scaled by ``(g + a_z) / g``). Position commands carry the acceleration that,
through that controller, gives the trajectory's; attitude commands (the GCS's own cascade
PI) get the drag term only. Without it a hunter flying a 5 m/s^2 plan ends ~1 m short of
its vertex and creeps in on the position loop alone (~1 s per e-fold).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gcs.hunt.cascade_pi import (
    DEFAULT_GAINS,
    DEFAULT_LIMITS,
    PIGains,
    PIState,
    ThrustLimits,
    position_control,
)
from gcs.hunt.obstacles import Obstacle, from_payload
from gcs.hunt.strategy import HunterState, Setpoint, Strategy, TargetState
from protocol.constants import STANDARD_GRAVITY
from protocol.payloads import Obstacle as ObstaclePayload

ControlMode = Literal["position", "attitude"]


@dataclass(frozen=True, eq=False)
class PositionCommand:
    """World ENU position/velocity/acceleration setpoint and ENU yaw (None: keep)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    yaw: float | None


@dataclass(frozen=True, eq=False)
class AttitudeCommand:
    """Attitude quaternion (w, x, y, z) body FRD -> NED, collective thrust 0..1."""

    q_ned: np.ndarray
    thrust: float


Command = PositionCommand | AttitudeCommand


@dataclass(frozen=True)
class VehicleFeedForward:
    """The vehicle model behind the feed-forward (defaults: the emulated PX4 quad's).

    ``drag_per_mass`` (1/s): linear drag over mass (SIH_KDV / SIH_MASS);
    ``vel_d_xy`` / ``vel_d_z``: PX4's velocity D gains on the measured acceleration
    (MPC_XY_VEL_D_ACC, MPC_Z_VEL_D_ACC); ``vel_i_xy`` and ``pos_p_xy``: PX4's horizontal
    velocity I and position P gains (MPC_XY_VEL_I_ACC, MPC_XY_P), with which the GCS follows
    how far PX4's velocity integrator has wound up during the hunt and takes that off the
    acceleration feed-forward (at most ``windup_max`` m/s^2; 0 for ``vel_i_xy``: off; see
    :class:`HuntController`); ``lift_lag_gain``: how much more vertical acceleration than
    planned is asked for, because the collective thrust reaches it late (motor lag and
    PX4's vertical velocity loop, which has no D term: MPC_Z_VEL_D_ACC 0) and the climbing
    hunters overshot their vertices by 3 cm and crept back during the capture hold; 0.15
    measured best (in-process, Figs. 4-7: length / bound 0.976 / 1.013 / 1.022 / 1.021 ->
    0.977 / 1.011 / 1.021 / 1.018; 0.3: 1.013 on Fig. 5, 0.4: 1.016); ``min_lift_frac``: the
    smallest ``(g + a_z) / g``
    the tilt correction divides by (a hard descent would otherwise blow it up).

    Attitude control: ``attitude_drag_per_mass`` is the drag the GCS's own thrust vector
    must add (SIH_KDV / SIH_MASS exactly: no PX4 velocity loop in between);
    ``attitude_lag_s`` is how long the vehicle takes from an attitude set-point to the
    acceleration it asks for: PX4's attitude P (MC_ROLL_P 4, a 0.25 s time constant) with
    the rate loop and motors, 0.24 s measured on the vehicle model (area above the
    normalised step response), plus the 50 Hz hold and one tick of transport; 0.3 s flies
    the hunts best. The controller compares the vehicle against the reference delayed by
    this lag less the lead the strategy already samples the acceleration at (see
    :class:`HuntController`).
    """

    drag_per_mass: float = 0.8
    vel_i_xy: float = 0.4
    pos_p_xy: float = 0.95
    windup_max: float = 0.15
    attitude_drag_per_mass: float = 1.0
    attitude_lag_s: float = 0.3
    vel_d_xy: float = 0.2
    vel_d_z: float = 0.0
    lift_lag_gain: float = 0.15
    min_lift_frac: float = 0.3
    tilt_correction: bool = True
    drag_z_frac: float = 1.0
    gravity: float = STANDARD_GRAVITY

    def position(self, accel: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """The acceleration setpoint (ENU, (..., 3)) for PX4's position controller so the
        vehicle accelerates at ``accel`` while flying at ``velocity``."""
        a = np.array(accel, dtype=float)
        a[..., :2] *= 1.0 + self.vel_d_xy
        a[..., 2] *= 1.0 + self.vel_d_z + self.lift_lag_gain
        drag = self.drag_per_mass * np.asarray(velocity, dtype=float)
        a[..., :2] += drag[..., :2]
        a[..., 2] += self.drag_z_frac * drag[..., 2]
        g = self.gravity
        if not self.tilt_correction:
            return a
        lift = np.maximum(g + a[..., 2], self.min_lift_frac * g)
        a[..., :2] *= (g / lift)[..., None]
        return a

    def attitude(self, accel: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """The acceleration feed-forward for the GCS's cascade PI (it maps the thrust vector
        itself): the trajectory's plus what drag takes at the reference velocity.

        Drag on the *reference* velocity, not the measured one: the vehicle's own drag then
        acts on the velocity error, a velocity damping of 1/s on top of Kpv (cancelling the
        measured drag instead flew 7 % long on the single-vehicle harness, 1.4 % this way).
        """
        v = np.asarray(velocity, dtype=float)
        return np.asarray(accel, dtype=float) + self.attitude_drag_per_mass * v


DEFAULT_FEEDFORWARD = VehicleFeedForward()


def hunt_obstacles(obstacles: Sequence[ObstaclePayload]) -> tuple[Obstacle, ...]:
    """The planner's geometry of the obstacles the picture holds."""
    return tuple(from_payload(o) for o in obstacles)


class HuntController:
    """One GCS control tick: the strategy's setpoints, as position commands or (attitude
    control) through the cascade PI into attitude + thrust, for the linked hunters.

    Attitude control with a feed-forward strategy: the acceleration feed-forward comes out
    of the vehicle ``attitude_lag_s`` later, so the vehicle flies the reference that late;
    the cascade PI compares it against the position and velocity set-points of
    ``reference_delay_s`` ago (default: the lag less the strategy's own
    ``feedforward_lead_s``, 0.3 - 0.12 = 0.18 s; horizontal axes only, the tilt is what
    lags) rather than fight the feed-forward. Without
    the delay the PI pushes the lagging vehicle ahead and it overshoots each vertex by
    ~0.35 m (single-vehicle harness, 6 m at 5 m/s^2); with it by 0.03 m.
    """

    def __init__(
        self,
        strategy: Strategy,
        control: ControlMode = "position",
        gains: PIGains = DEFAULT_GAINS,
        limits: ThrustLimits = DEFAULT_LIMITS,
        reference_delay_s: float | None = None,
        yaw_rate_max: float = 0.5,
        start_yaw_enu: float = float(np.pi / 2),
    ) -> None:
        if control not in ("position", "attitude"):
            raise ValueError(f"control must be position or attitude, got {control!r}")
        self.strategy = strategy
        self.control = control
        self.gains = gains
        self.limits = limits
        self._pi: dict[int, PIState] = {}
        ff = getattr(strategy, "feedforward", None)
        self.feedforward: VehicleFeedForward | None = (
            ff if isinstance(ff, VehicleFeedForward) else None
        )
        if reference_delay_s is None:
            lead = float(getattr(getattr(strategy, "config", None), "feedforward_lead_s", 0.0))
            lag = self.feedforward.attitude_lag_s if self.feedforward is not None else 0.0
            reference_delay_s = max(lag - lead, 0.0)
        if not reference_delay_s >= 0.0:
            raise ValueError(f"reference_delay_s must be >= 0, got {reference_delay_s!r}")
        self.reference_delay_s = float(reference_delay_s)
        if not yaw_rate_max >= 0.0:
            raise ValueError(f"yaw_rate_max must be >= 0, got {yaw_rate_max!r}")
        self.yaw_rate_max = float(yaw_rate_max)
        self.start_yaw_enu = float(start_yaw_enu)
        self._yaw: dict[int, float] = {}  # attitude mode: the heading last commanded (ENU)
        # per hunter: (t, position set-point, velocity set-point), oldest first
        self._refs: dict[int, deque[tuple[float, np.ndarray, np.ndarray]]] = {}
        # position control: per hunter, the horizontal wind-up of PX4's velocity integrator
        # since the hunt began (m/s^2, ENU) and the set-point it is flying (position, velocity)
        self._windup: dict[int, np.ndarray] = {}
        self._sent: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def _delayed(self, t: float, sp: Setpoint) -> tuple[np.ndarray, np.ndarray]:
        """The position and velocity set-points of ``reference_delay_s`` before ``t`` (x, y)."""
        pos, vel = np.asarray(sp.position, float), np.asarray(sp.velocity, float)
        if self.reference_delay_s <= 0.0:
            return pos, vel
        hist = self._refs.setdefault(sp.sysid, deque())
        hist.append((t, pos, vel))
        cut = t - self.reference_delay_s + 1e-9
        while len(hist) > 1 and hist[1][0] <= cut:
            hist.popleft()
        _, p_old, v_old = hist[0]
        # horizontal only: the vertical acceleration is collective thrust (motor lag 0.05 s),
        # which the strategy's lead already covers
        return np.concatenate([p_old[:2], pos[2:]]), np.concatenate([v_old[:2], vel[2:]])

    def _unwound(self, sp: Setpoint, hunter: HunterState | None, acc: np.ndarray,
                 dt: float) -> np.ndarray:
        """Position control: ``acc`` less PX4's velocity-integrator wind-up since the hunt
        began, integrated here from the set-point last sent and the measured state.

        Why: the vehicle lags its reference while it accelerates at 5 m/s^2, PX4's velocity
        integrator (MPC_XY_VEL_I_ACC) integrates that lag, and after arrival it holds the
        hunter about 5 cm off the vertex and lets it creep for seconds: that creep during the
        capture hold was all of what Figs. 4-7 flew beyond the plans. The cap
        (``windup_max``, 0.15 m/s^2) is about what the hover offset shows PX4 holding (1.8 x
        0.95 x 5 cm); the estimate alone runs larger, as PX4 stops integrating while its
        thrust saturates and this does not know when. Measured (in-process, 5 seeds):
        length / bound 0.983 / 1.018 / 1.040 / 1.026 -> 0.976 / 1.013 / 1.036 / 1.021 on
        Figs. 4-7, capture times within 0.05 s."""
        ff = self.feedforward
        if ff is None or ff.vel_i_xy <= 0.0 or hunter is None:
            return acc
        wound = self._windup.setdefault(sp.sysid, np.zeros(3))
        sent = self._sent.get(sp.sysid)
        if sent is not None:
            p_sp, v_sp = sent
            err = v_sp[:2] + ff.pos_p_xy * (p_sp[:2] - hunter.position[:2]) - hunter.velocity[:2]
            wound[:2] += ff.vel_i_xy * err * dt
            norm = float(np.linalg.norm(wound[:2]))
            if norm > ff.windup_max:
                wound[:2] *= ff.windup_max / norm
        self._sent[sp.sysid] = (np.asarray(sp.position, float), np.asarray(sp.velocity, float))
        return np.asarray(acc, dtype=float) - wound

    def _integral(self, sysid: int) -> np.ndarray:
        pi = self._pi.get(sysid)
        return np.zeros(3) if pi is None else np.asarray(pi.integral, dtype=float).reshape(3)

    def _slew_yaw(self, sysid: int, wanted: float | None, dt: float) -> float:
        """Attitude mode: the commanded heading turns towards ``wanted`` (None: keep) at
        ``yaw_rate_max``, from ``start_yaw_enu`` (the heading the vehicles take off with)."""
        yaw = self._yaw.get(sysid, self.start_yaw_enu)
        if wanted is not None:
            err = (wanted - yaw + np.pi) % (2.0 * np.pi) - np.pi
            step = self.yaw_rate_max * dt
            yaw += float(np.clip(err, -step, step))
        self._yaw[sysid] = yaw
        return yaw

    def reset(self) -> None:
        self.strategy.reset()
        self._pi.clear()
        self._refs.clear()
        self._windup.clear()
        self._sent.clear()
        self._yaw.clear()

    def tick(
        self,
        t: float,
        dt: float,
        hunters: Sequence[HunterState],
        target: TargetState,
        obstacles: Sequence[Obstacle],
        linked: Mapping[int, bool] | None = None,
    ) -> dict[int, Command]:
        """Commands for the hunters whose link is up (``linked[sysid]``, default all)."""
        setpoints = self.strategy.step(t, hunters, target, obstacles)
        by_id = {h.sysid: h for h in hunters}
        out: dict[int, Command] = {}
        live: list[Setpoint] = []
        for sp in setpoints:
            if linked is not None and not linked.get(sp.sysid, True):
                self._pi.pop(sp.sysid, None)  # restart the integrator when it comes back
                self._refs.pop(sp.sysid, None)
                self._windup.pop(sp.sysid, None)
                self._sent.pop(sp.sysid, None)
                continue
            if self.control == "position":
                acc = sp.acceleration
                if self.feedforward is not None:
                    acc = self.feedforward.position(acc, sp.velocity)
                    acc = self._unwound(sp, by_id.get(sp.sysid), acc, dt)
                out[sp.sysid] = PositionCommand(sp.position, sp.velocity, acc, sp.yaw)
            else:
                live.append(sp)
        if live:
            # One vectorised cascade-PI step for every linked hunter.
            hs = [by_id[sp.sysid] for sp in live]
            state = PIState(np.array([self._integral(sp.sysid) for sp in live]))
            acc_ff = np.array([sp.acceleration for sp in live])
            if self.feedforward is not None:
                acc_ff = self.feedforward.attitude(acc_ff, np.array([sp.velocity for sp in live]))
                refs = [self._delayed(t, sp) for sp in live]
            else:
                refs = [(sp.position, sp.velocity) for sp in live]
            att, state = position_control(
                state,
                np.array([h.position for h in hs]),
                np.array([h.velocity for h in hs]),
                np.array([r[0] for r in refs]),
                np.array([r[1] for r in refs]),
                acc_ff,
                np.array([self._slew_yaw(sp.sysid, sp.yaw, dt) for sp in live]),
                dt,
                self.gains,
                self.limits,
            )
            q = np.asarray(att.q, dtype=float).reshape(len(live), 4)
            thrust = np.asarray(att.thrust, dtype=float).reshape(len(live))
            for i, sp in enumerate(live):
                self._pi[sp.sysid] = PIState(np.array(state.integral[i]))
                out[sp.sysid] = AttitudeCommand(q[i], float(thrust[i]))
        return out
