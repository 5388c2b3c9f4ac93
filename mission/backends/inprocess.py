"""In-process backend: the same vehicle models, world and strategy, stepped in lockstep.

Deterministic and as fast as the CPU allows (``uav-hunt run --inprocess``).
What the SITL run carries over MAVLink and zenoh is handed over here in
memory: commands go into each VehicleModel's offboard input exactly as the
vehicle process would apply a SET_POSITION_TARGET_LOCAL_NED or
SET_ATTITUDE_TARGET; the vehicles share their truth through a LocalWorld
in place of zenoh, with the same WorldCoupling (downwash, collisions). This
backend is the in-memory stand-in of the MAVLink boundary (gcs.fleet.frames):
it is where world ENU meets each vehicle's local NED when no MAVLink is in
between, and it applies the same formulas, :mod:`protocol.frames`'.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import math
from collections.abc import Mapping, Sequence

import numpy as np

from gcs.hunt.controller import AttitudeCommand, Command, PositionCommand
from gcs.hunt.strategy import HunterState
from gcs.hunt.strategy import TargetState as HuntTarget
from mission.backends.contract import (
    BackendEvent,
    BackendUnsupported,
    CommandOutcome,
    Fault,
    LandedState,
    PictureStatus,
    VehicleCommand,
    VehicleStatus,
)
from mission.errors import VehicleFault
from protocol.constants import WORLD_RATE_HZ
from protocol.frames import (
    enu_to_ned,
    ned_to_enu,
    point_enu_to_ned,
    point_ned_to_enu,
    yaw_enu_to_ned,
)
from protocol.mavlink import mavlink
from protocol.payloads import Obstacle, VehicleTruth
from protocol.px4 import FlightMode, MainMode
from vehicle_emulator.commander import ACCEPTED
from vehicle_emulator.control import AttitudeSetpoint, TrajectorySetpoint
from vehicle_emulator.dynamics import STEP_S
from vehicle_emulator.params import ParamStore
from vehicle_emulator.vehicle import VehicleModel
from vehicle_emulator.world_coupling import WorldCoupling
from vehicle_emulator.world_link import WorldView
from world_emulator.world import StaticTarget, TargetState, WorldDescription

log = logging.getLogger(__name__)

WORLD_TICK_S = 1.0 / WORLD_RATE_HZ  # the world process's publish period
NAN = math.nan


def _vec3(v) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


_LANDED: dict[int, LandedState] = {
    mavlink.MAV_LANDED_STATE_UNDEFINED: "undefined",
    mavlink.MAV_LANDED_STATE_ON_GROUND: "on_ground",
    mavlink.MAV_LANDED_STATE_IN_AIR: "in_air",
    mavlink.MAV_LANDED_STATE_TAKEOFF: "takeoff",
    mavlink.MAV_LANDED_STATE_LANDING: "landing",
}
FORCE = True


class LocalWorld:
    """Shared in-memory world: the vehicles' latest truth, the obstacles, the target."""

    def __init__(self, world: WorldDescription) -> None:
        self.world = world
        self.truths: dict[int, VehicleTruth] = {}
        self.t = 0.0
        self.target: TargetState = world.target.start()
        self.obstacles: tuple[Obstacle, ...] = world.obstacles_at(0.0)

    def tick(self, t: float) -> None:
        hunters = np.array([tr.position for tr in self.truths.values()]).reshape(-1, 3)
        self.target = self.world.target.advance(self.target, t, hunters)
        self.obstacles = self.world.obstacles_at(t)
        self.t = t


class LocalLink:
    """A vehicle's view of the LocalWorld, with the WorldLink interface WorldCoupling uses."""

    available = True

    def __init__(self, world: LocalWorld, sysid: int) -> None:
        self.world, self.sysid = world, sysid

    def snapshot(self) -> WorldView:
        others = tuple(t for s, t in sorted(self.world.truths.items()) if s != self.sysid)
        return WorldView(available=True, neighbours=others, obstacles=self.world.obstacles)

    def publish(self, truth: VehicleTruth) -> None:
        self.world.truths[self.sysid] = truth


class InProcessBackend:
    """N vehicle models and the world, advanced together in simulation time."""

    def __init__(
        self,
        world: WorldDescription,
        homes: Sequence[tuple[float, float]],
        params: Mapping[str, float] | None = None,
    ) -> None:
        self.world = LocalWorld(world)
        self.homes = [(float(h[0]), float(h[1])) for h in homes]
        self.sysids = tuple(range(1, len(homes) + 1))
        self.vehicles: dict[int, VehicleModel] = {}
        self.couplings: dict[int, WorldCoupling] = {}
        for sysid, home in zip(self.sysids, self.homes, strict=True):
            store = ParamStore()
            store.set("MAV_SYS_ID", sysid)
            for name, value in (params or {}).items():
                store.set(name, value)
            self.vehicles[sysid] = VehicleModel(store)
            self.couplings[sysid] = WorldCoupling(LocalLink(self.world, sysid), sysid, home)
        self._t = 0.0
        self._step_to = 0.0  # the simulation time advance() steps to, in whole model steps
        self._next_world = 0.0
        self._events: list[BackendEvent] = []
        self._last_said: dict[int, str] = {}
        self.world.tick(0.0)
        # Wall-clock pacing, for a face that people watch (the console): None steps as fast
        # as the CPU allows without ever yielding (batch runs); K paces simulation time at
        # K x wall time and yields to the event loop every world tick; math.inf yields only.
        self.pace: float | None = None
        self._pace_anchor: tuple[float, float] | None = None  # (wall, simulation) s

    # ---- time ---------------------------------------------------------------------------
    def now(self) -> float:
        return self._t

    def flown_while_computing(self, wall_s: float) -> float:
        return 0.0  # the models step only when the GCS advances them

    async def advance(self, dt: float) -> None:
        """Step the models ``dt`` on, in whole model steps: the remainder carries over to
        the next call, so that 50 ms ticks of 4 ms steps average 50 ms (12 or 13 steps), not
        12 steps each (a 20.8 Hz hunt). At least one step."""
        self._step_to = max(self._step_to + dt, self._t)
        steps = max(1, int(math.floor((self._step_to - self._t) / STEP_S + 1e-6)))
        for _ in range(steps):
            self._step()
        await self._paced()

    async def _paced(self) -> None:
        """With ``pace`` set: wait until the wall clock has caught up, yielding to the loop."""
        if self.pace is None:
            return
        loop = asyncio.get_running_loop()
        wall = loop.time()
        if math.isinf(self.pace):  # unpaced: let the loop run every 20 ms of wall time
            if self._pace_anchor is None or wall - self._pace_anchor[0] >= 0.02:
                self._pace_anchor = (wall, self._t)
                await asyncio.sleep(0)
            return
        if self._pace_anchor is None:
            self._pace_anchor = (wall, self._t)
        w0, t0 = self._pace_anchor
        delay = w0 + (self._t - t0) / self.pace - wall
        if delay < -0.5:  # fell behind (a long plan): do not race to catch up
            self._pace_anchor, delay = (wall, self._t), 0.0
        await asyncio.sleep(max(delay, 0.0))

    def _step(self) -> None:
        for sysid, v in self.vehicles.items():
            c = self.couplings[sysid]
            v.step(c.external_force(v))
            c.after_step(v)
            for severity, text in v.commander.take_events():
                self._say(sysid, severity, text)
        self._t += STEP_S
        if self._t + 1e-9 >= self._next_world:
            self._next_world += WORLD_TICK_S
            self.world.tick(self._t)

    def _say(self, sysid: int, severity: int, text: str) -> None:
        entry = mavlink.enums["MAV_SEVERITY"].get(severity)
        name = entry.name.removeprefix("MAV_SEVERITY_") if entry else str(severity)
        self._events.append(BackendEvent(self._t, sysid, "statustext", f"[{name}] {text}"))
        self._last_said[sysid] = text

    def check(self) -> list[Fault]:
        """Nothing can die in-process."""
        return []

    # ---- what the GCS sees ------------------------------------------------------------
    def _enu(self, sysid: int, v: VehicleModel) -> tuple[np.ndarray, np.ndarray]:
        east, north = self.homes[sysid - 1]
        home = (east, north, 0.0)  # the local NED origin: home, on the ground
        return (
            np.array(point_ned_to_enu(v.state.position, home)),
            np.array(ned_to_enu(v.state.velocity)),
        )

    def hunters(self) -> list[HunterState]:
        out = []
        for sysid, v in self.vehicles.items():
            p, vel = self._enu(sysid, v)
            out.append(HunterState(sysid, p, vel, in_air=not v.commander.landed))
        return out

    def linked(self) -> dict[int, bool]:
        return {s: True for s in self.sysids}

    def target(self) -> HuntTarget | None:
        t = self.world.target
        return HuntTarget(np.array(t.position), np.array(t.velocity))

    def obstacles(self) -> tuple[Obstacle, ...]:
        return self.world.obstacles

    def vehicle_status(self) -> dict[int, VehicleStatus]:
        out = {}
        for sysid, v in self.vehicles.items():
            p, vel = self._enu(sysid, v)
            out[sysid] = VehicleStatus(
                sysid=sysid,
                linked=True,
                heartbeat_age_s=0.0,
                mode=v.commander.mode,
                armed=v.commander.armed,
                landed_state=_LANDED.get(v.commander.landed_state, "undefined"),
                position=p,
                velocity=vel,
                battery_remaining=v.battery.remaining,
            )
        return out

    def picture(self) -> PictureStatus:
        return PictureStatus(age_s=0.0, stale=False)

    def take_events(self) -> list[BackendEvent]:
        out, self._events = self._events, []
        return out

    def truth(self) -> dict[int, VehicleTruth]:
        return dict(self.world.truths)

    # ---- commands -----------------------------------------------------------------------
    def command(self, commands: Mapping[int, Command]) -> None:
        for sysid, cmd in commands.items():
            v = self.vehicles[sysid]
            east, north = self.homes[sysid - 1]
            home = (east, north, 0.0)
            if isinstance(cmd, PositionCommand):
                sp = TrajectorySetpoint(
                    point_enu_to_ned(_vec3(cmd.position), home),
                    enu_to_ned(_vec3(cmd.velocity)),
                    enu_to_ned(_vec3(cmd.acceleration)),
                    NAN if cmd.yaw is None else yaw_enu_to_ned(float(cmd.yaw)),
                )
                v.offboard_setpoint(sp)
            elif isinstance(cmd, AttitudeCommand):
                w, x, y, z = (float(c) for c in cmd.q_ned)
                v.offboard_setpoint(AttitudeSetpoint((w, x, y, z), float(cmd.thrust)))

    async def takeoff_all(self, altitude: float, timeout: float = 30.0) -> None:
        for sysid, v in self.vehicles.items():
            v.set_param("MIS_TAKEOFF_ALT", altitude)
            if v.commander.arm(v.state, v.now) != ACCEPTED:
                raise VehicleFault(sysid, f"arming refused {self._why(sysid)}")
            if v.commander.takeoff(v.state, v.now, NAN, 0.0) != ACCEPTED:
                raise VehicleFault(sysid, f"takeoff refused {self._why(sysid)}")
        await self._until(
            lambda: all(
                v.commander.mode == FlightMode.HOLD and not v.commander.landed
                for v in self.vehicles.values()
            ),
            timeout,
            "takeoff",
        )

    async def start_offboard_all(self) -> None:
        for sysid, v in self.vehicles.items():
            if v.commander.set_mode(MainMode.OFFBOARD, 0, v.state, v.now) != ACCEPTED:
                raise VehicleFault(sysid, f"offboard refused {self._why(sysid)}")

    def _why(self, sysid: int) -> str:
        """The vehicle's last STATUSTEXT, in parentheses (drains the commander's queue)."""
        for severity, text in self.vehicles[sysid].commander.take_events():
            self._say(sysid, severity, text)
        said = self._last_said.pop(sysid, "")
        return f"({said})" if said else ""

    async def land_all(self, sysids: Sequence[int] | None = None, timeout: float = 60.0) -> None:
        chosen = [self.vehicles[s] for s in (self.sysids if sysids is None else sysids)]
        for v in chosen:
            if v.commander.armed:
                v.commander.land(v.state, v.now)
        await self._until(lambda: not any(v.commander.armed for v in chosen), timeout, "landing")

    async def vehicle_command(
        self, sysid: int, command: VehicleCommand, altitude: float | None = None
    ) -> CommandOutcome:
        v = self.vehicles[sysid]
        c, st, now = v.commander, v.state, v.now
        self._last_said.pop(sysid, None)
        if command == "arm":
            result = c.arm(st, now)
        elif command == "disarm":
            result = c.disarm(False, now)
        elif command == "kill":
            result = c.disarm(FORCE, now)
        elif command == "takeoff":
            if altitude is not None:
                v.set_param("MIS_TAKEOFF_ALT", altitude)
            result = c.takeoff(st, now, NAN, 0.0)
        elif command == "hold":
            result = c.set_mode(FlightMode.HOLD.main, FlightMode.HOLD.sub, st, now)
        elif command == "land":
            result = c.land(st, now)
        elif command == "rtl":
            result = c.return_to_launch(st, now)
        else:
            raise ValueError(f"unknown vehicle command {command!r}")
        entry = mavlink.enums["MAV_RESULT"].get(result)
        name = entry.name.removeprefix("MAV_RESULT_") if entry else str(result)
        detail = self._why(sysid).strip("()") if result != ACCEPTED else ""
        return CommandOutcome(sysid, command, result == ACCEPTED, name, detail)

    async def get_param(self, sysid: int, name: str) -> float:
        return float(self.vehicles[sysid].params[name])

    async def set_param(self, sysid: int, name: str, value: float) -> float:
        return float(self.vehicles[sysid].set_param(name, value))

    def move_target(self, position: Sequence[float]) -> None:
        """A static target jumps to ``position`` (ENU); other motions cannot be moved."""
        if not isinstance(self.world.world.target, StaticTarget):
            raise BackendUnsupported("only a static target can be moved")
        p = tuple(float(c) for c in position)
        if len(p) != 3 or not all(math.isfinite(c) for c in p):
            raise ValueError(f"target position must be three finite numbers, got {position!r}")
        self.world.world = dataclasses.replace(self.world.world, target=StaticTarget(p))
        self.world.target = TargetState(self._t, p)

    async def _until(self, done, timeout: float, what: str) -> None:
        end = self._t + timeout
        ticks = 0
        while not done():
            if self._t >= end:
                raise VehicleFault(None, f"{what} not done within {timeout:.0f} s")
            self._step()
            ticks += 1
            if self.pace is not None and ticks * STEP_S >= WORLD_TICK_S - 1e-9:
                ticks = 0
                await self._paced()

    async def close(self) -> None:
        pass
