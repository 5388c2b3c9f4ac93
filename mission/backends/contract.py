"""The backend contract: what every face of the mission flies through.

The hunt script (:mod:`mission.hunt`), the scripting API (:mod:`mission.api`)
and the operator console call these methods and nothing else, whether the
vehicles are emulator processes or PX4 over MAVLink
(:class:`~mission.backends.mavlink.MavlinkBackend`) or models stepped in this
process (:class:`~mission.backends.inprocess.InProcessBackend`).

Conventions, for every method:

- Positions and velocities are in the world frame ENU (x east, y north, z up;
  metres, m/s), already converted from each vehicle's local NED.
- Time is simulation seconds on the backend's own clock (:meth:`Backend.now`):
  the vehicles' clock in a MAVLink run, the lockstep clock in-process. Nothing
  here reads the wall clock on the caller's behalf.
- Vehicles are named by MAVLink system id (``sysids``: 1..N in scenario order).
- A vehicle that refuses a command is an outcome, not an exception:
  :meth:`Backend.vehicle_command` returns a :class:`CommandOutcome`. The bulk
  phase helpers (``takeoff_all``, ``start_offboard_all``, ``land_all``) raise
  :class:`mission.errors.VehicleFault` naming the vehicle and the reason.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, Protocol, get_args, runtime_checkable

import numpy as np

from gcs.hunt.controller import Command
from gcs.hunt.strategy import HunterState, TargetState
from protocol.payloads import Obstacle, VehicleTruth
from protocol.px4 import FlightMode

RunMode = Literal["sitl", "inprocess", "external"]
RUN_MODES: tuple[RunMode, ...] = get_args(RunMode)

VehicleCommand = Literal["arm", "disarm", "takeoff", "hold", "land", "rtl", "kill"]
VEHICLE_COMMANDS: tuple[VehicleCommand, ...] = get_args(VehicleCommand)

LandedState = Literal["undefined", "on_ground", "in_air", "takeoff", "landing"]


@dataclass(frozen=True, eq=False)
class VehicleStatus:
    """One vehicle as the ground station knows it now (what a fleet table shows)."""

    sysid: int
    linked: bool  # heartbeats arriving (False once lost)
    heartbeat_age_s: float | None  # simulation s since the last heartbeat; None: never seen
    mode: FlightMode | None  # PX4 flight mode; None: unknown
    armed: bool
    landed_state: LandedState
    position: np.ndarray | None  # (3,) world ENU, m; None until the vehicle's frame is known
    velocity: np.ndarray | None  # (3,) world ENU, m/s
    battery_remaining: float | None  # 0..1; None: not reported

    @property
    def in_air(self) -> bool:
        return self.landed_state in ("in_air", "takeoff", "landing")

    @property
    def mode_name(self) -> str:
        """The mode as PX4 and QGroundControl name it (``Hold``, ``Offboard``, ...)."""
        return self.mode.label if self.mode is not None else "-"


@dataclass(frozen=True)
class CommandOutcome:
    """What a vehicle answered to one operator command."""

    sysid: int
    command: VehicleCommand
    accepted: bool
    result: str  # MAV_RESULT name (ACCEPTED, TEMPORARILY_REJECTED, DENIED, ...) or NO_ACK
    detail: str = ""  # the vehicle's STATUSTEXT that explains a refusal, if any

    def __str__(self) -> str:
        text = f"vehicle {self.sysid}: {self.command} -> {self.result}"
        return f"{text} ({self.detail})" if self.detail else text


EventKind = Literal["statustext", "link_lost", "link_back", "mode", "armed", "landed"]


@dataclass(frozen=True)
class BackendEvent:
    """Something a vehicle said or did, stamped with the backend's clock."""

    t: float  # simulation s (Backend.now() when it was seen)
    sysid: int
    kind: EventKind
    text: str


@dataclass(frozen=True)
class PictureStatus:
    """How fresh the target/obstacle picture is."""

    age_s: float | None  # simulation s since the target was last seen; None: never
    stale: bool
    reason: str = ""  # why stale, for people


FaultKind = Literal[
    "vehicle_exited",  # a vehicle process died
    "world_exited",  # the world process died
    "link_lost",  # a vehicle's heartbeats stopped
    "link_back",
    "picture_lost",  # the target picture went stale
    "picture_back",
    "command_failed",  # a vehicle refused or did not do what a phase needed
    "clock_behind",  # the vehicles cannot hold the speed factor
    "interrupted",  # the operator stopped the run (Ctrl-C)
]


@dataclass(frozen=True)
class Fault:
    """Something that went wrong during a run, for the report's ``faults`` list."""

    what: FaultKind
    t: float  # simulation s on the backend's clock
    sysid: int | None = None  # the vehicle it concerns, if one
    detail: str = ""

    def as_dict(self) -> dict[str, object]:
        t = round(self.t, 3)
        return {"what": self.what, "sysid": self.sysid, "t": t, "detail": self.detail}


class BackendUnsupported(RuntimeError):
    """The backend cannot do this (e.g. moving the target of a world it does not own)."""


@runtime_checkable
class Backend(Protocol):
    """Vehicles, the picture and the clock, as one ground station sees them."""

    sysids: tuple[int, ...]
    """The vehicles' MAVLink system ids, in scenario order."""

    # ---- time -------------------------------------------------------------------------
    def now(self) -> float:
        """Simulation seconds on the backend's clock (monotonic, never goes back)."""
        ...

    async def advance(self, dt: float) -> None:
        """Let ``dt`` simulation seconds pass (MAVLink: paced to the vehicles' clock)."""
        ...

    def flown_while_computing(self, wall_s: float) -> float:
        """Simulation seconds the vehicles flew on while the GCS computed for ``wall_s``
        wall seconds without yielding (MAVLink: ``wall_s`` times the speed factor, as the
        vehicles' clock ran on; :meth:`now` cannot show it until the telemetry queued
        meanwhile is read. In-process: 0, the models wait for the GCS)."""
        ...

    def check(self) -> list[Fault]:
        """The faults seen since the last call (a vehicle or the world process exited, the
        vehicles' clock fell behind the speed factor). A run degrades on them, it does not
        stop: a dead vehicle's link is then lost, a dead world's picture goes stale. Raises
        :class:`mission.errors.RunFault` when the run cannot safely go on."""
        ...

    # ---- what the ground station sees --------------------------------------------------
    def hunters(self) -> list[HunterState]:
        """Every vehicle's position and velocity (ENU) at :meth:`now`, in ``sysids`` order
        (a backend whose vehicles measure at other instants moves each position there).

        A vehicle whose link is lost keeps its last known state.
        """
        ...

    def linked(self) -> dict[int, bool]:
        """Per sysid: is the vehicle's link alive."""
        ...

    def vehicle_status(self) -> dict[int, VehicleStatus]:
        """Per sysid: link, mode, arming, landed state, position, battery (a fleet table)."""
        ...

    def target(self) -> TargetState | None:
        """The target now (ENU), extrapolated over the picture's age; None when stale."""
        ...

    def obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles now (ENU), moving ones extrapolated."""
        ...

    def picture(self) -> PictureStatus:
        """Age and staleness of the target picture."""
        ...

    def take_events(self) -> list[BackendEvent]:
        """The vehicle events seen since the last call (STATUSTEXT, link, mode, ...)."""
        ...

    def truth(self) -> dict[int, VehicleTruth]:
        """Simulation truth per sysid (downwash exposure, collisions), for reports only.

        Empty when the vehicles are not simulated by this run's world. The hunt
        never reads it.
        """
        ...

    # ---- commands ---------------------------------------------------------------------
    def command(self, commands: Mapping[int, Command]) -> None:
        """Set each vehicle's offboard setpoint (position or attitude); streamed until
        replaced or stopped."""
        ...

    async def takeoff_all(self, altitude: float) -> None:
        """Arm every vehicle and take off to ``altitude`` m above home; returns holding."""
        ...

    async def start_offboard_all(self) -> None:
        """Switch every vehicle to Offboard (their setpoints are already streaming)."""
        ...

    async def land_all(self, sysids: Sequence[int] | None = None) -> None:
        """Stop the setpoints, land the armed vehicles (all, or ``sysids``) and wait until
        they have disarmed; vehicles whose link is lost are skipped."""
        ...

    async def vehicle_command(
        self, sysid: int, command: VehicleCommand, altitude: float | None = None
    ) -> CommandOutcome:
        """One operator command to one vehicle; ``altitude`` (m above home) for takeoff.

        ``hold``, ``land``, ``rtl`` and ``kill`` stop the vehicle's setpoint stream first.
        """
        ...

    async def get_param(self, sysid: int, name: str) -> float:
        """A PX4 parameter's value as the vehicle holds it."""
        ...

    async def set_param(self, sysid: int, name: str, value: float) -> float:
        """Set a PX4 parameter; the value the vehicle stored (read back)."""
        ...

    def move_target(self, position: Sequence[float]) -> None:
        """Move a static target of the simulated world to ``position`` (ENU).

        Raises :class:`BackendUnsupported` when this run does not own the world.
        """
        ...

    async def close(self) -> None:
        """Stop streams, close links and stop every process this backend started."""
        ...


__all__ = [
    "RUN_MODES",
    "VEHICLE_COMMANDS",
    "Backend",
    "BackendEvent",
    "BackendUnsupported",
    "CommandOutcome",
    "Fault",
    "FaultKind",
    "LandedState",
    "PictureStatus",
    "RunMode",
    "VehicleCommand",
    "VehicleStatus",
]
