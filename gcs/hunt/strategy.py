"""Value types shared by hunting strategies, and the ``Strategy`` protocol.

A strategy turns the GCS's picture (hunters, target, obstacles; ENU world
frame, SI units) into one set-point per hunter at time ``t`` (simulation
seconds, passed in explicitly). The proposed method and the baselines all
implement :class:`Strategy`, so a comparison differs in the strategy alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from gcs.hunt.obstacles import Obstacle


def _vec3(value: object, name: str) -> np.ndarray:
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}")
    arr.setflags(write=False)
    return arr


def _zeros3() -> np.ndarray:
    return np.zeros(3)


@dataclass(frozen=True, eq=False)
class HunterState:
    """A hunter as the GCS knows it: MAVLink system id, ENU position (m), velocity (m/s)."""

    sysid: int
    position: np.ndarray
    velocity: np.ndarray = field(default_factory=_zeros3)
    in_air: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec3(self.position, "hunter position"))
        object.__setattr__(self, "velocity", _vec3(self.velocity, "hunter velocity"))


@dataclass(frozen=True, eq=False)
class TargetState:
    """The target: ENU position (m) and velocity (m/s)."""

    position: np.ndarray
    velocity: np.ndarray = field(default_factory=_zeros3)

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec3(self.position, "target position"))
        object.__setattr__(self, "velocity", _vec3(self.velocity, "target velocity"))


@dataclass(frozen=True, eq=False)
class Setpoint:
    """A set-point for hunter ``sysid``: ENU position, velocity, acceleration feed-forward.

    ``yaw`` is the ENU heading (rad, from east, counter-clockwise); None keeps
    the current heading.
    """

    sysid: int
    position: np.ndarray
    velocity: np.ndarray = field(default_factory=_zeros3)
    acceleration: np.ndarray = field(default_factory=_zeros3)
    yaw: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec3(self.position, "set-point position"))
        object.__setattr__(self, "velocity", _vec3(self.velocity, "set-point velocity"))
        object.__setattr__(self, "acceleration",
                           _vec3(self.acceleration, "set-point acceleration"))


@runtime_checkable
class Strategy(Protocol):
    """A hunting strategy: deterministic given its seed and the inputs."""

    replans: int
    """How many plans the strategy has made since ``reset`` (0 for one that never plans)."""

    def reset(self) -> None:
        """Forget all plans and restart the random stream from the seed."""
        ...

    def step(
        self,
        t: float,
        hunters: Sequence[HunterState],
        target: TargetState,
        obstacles: Sequence[Obstacle],
    ) -> list[Setpoint]:
        """Set-points at time ``t``, one per hunter, in the order of ``hunters``."""
        ...

    def vertex_offsets(self) -> dict[int, np.ndarray]:
        """Each hunter's assigned vertex as an offset from the target (ENU, m), by sysid.

        Empty before the first step. What capture is measured against.
        """
        ...

    def start_plan_later(self, delay: float) -> None:
        """The newest plan's trajectories start ``delay`` s (simulation) later.

        Planning takes real time while real vehicles fly on: a caller that measured
        how long the step that made a plan took calls this right after that step,
        so the setpoints do not run ahead of the hunters. A no-op for a strategy
        that does not plan.
        """
        ...
