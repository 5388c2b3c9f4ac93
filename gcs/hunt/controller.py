"""One GCS control tick of the hunt: picture + hunters -> strategy -> vehicle commands.

Pure (no I/O, time passed in). In position mode each hunter gets its
strategy setpoint (position + velocity + acceleration feed-forward, yaw);
the vehicle's own controller closes the loop. In attitude mode the GCS's
cascade PI (paper eq. 14-16) closes it and each hunter gets an attitude
quaternion (NED/FRD, as SET_ATTITUDE_TARGET carries it) and a collective
thrust. A hunter whose link is lost stays in the strategy's picture at its
last known state, so the others keep their vertices, but gets no command.
"""

from __future__ import annotations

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


def hunt_obstacles(obstacles: Sequence[ObstaclePayload]) -> tuple[Obstacle, ...]:
    """The planner's geometry of the obstacles the picture holds."""
    return tuple(from_payload(o) for o in obstacles)


class HuntController:
    """One GCS control tick: the strategy's setpoints, as position commands or (attitude
    control) through the cascade PI into attitude + thrust, for the linked hunters."""

    def __init__(
        self,
        strategy: Strategy,
        control: ControlMode = "position",
        gains: PIGains = DEFAULT_GAINS,
        limits: ThrustLimits = DEFAULT_LIMITS,
    ) -> None:
        if control not in ("position", "attitude"):
            raise ValueError(f"control must be position or attitude, got {control!r}")
        self.strategy = strategy
        self.control = control
        self.gains = gains
        self.limits = limits
        self._pi: dict[int, PIState] = {}

    def _integral(self, sysid: int) -> np.ndarray:
        pi = self._pi.get(sysid)
        return np.zeros(3) if pi is None else np.asarray(pi.integral, dtype=float).reshape(3)

    def reset(self) -> None:
        self.strategy.reset()
        self._pi.clear()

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
                continue
            if self.control == "position":
                out[sp.sysid] = PositionCommand(sp.position, sp.velocity, sp.acceleration, sp.yaw)
            else:
                live.append(sp)
        if live:
            # One vectorised cascade-PI step for every linked hunter.
            hs = [by_id[sp.sysid] for sp in live]
            state = PIState(np.array([self._integral(sp.sysid) for sp in live]))
            att, state = position_control(
                state,
                np.array([h.position for h in hs]),
                np.array([h.velocity for h in hs]),
                np.array([sp.position for sp in live]),
                np.array([sp.velocity for sp in live]),
                np.array([sp.acceleration for sp in live]),
                np.array([sp.yaw if sp.yaw is not None else 0.0 for sp in live]),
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
