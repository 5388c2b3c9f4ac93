"""In-process backend: the same vehicle models, world and strategy, stepped in lockstep.

Deterministic and as fast as the CPU allows (``uav-hunt run --inprocess``).
What the SITL run carries over MAVLink and zenoh is handed over here in
memory: commands go into each VehicleModel's offboard input exactly as the
vehicle process would apply a SET_POSITION_TARGET_LOCAL_NED or
SET_ATTITUDE_TARGET; the vehicles share their truth through a LocalWorld
in place of zenoh, with the same WorldCoupling (downwash, collisions). This
backend is the in-memory counterpart of the MAVLink boundary, so it is the
one place outside the fleet that maps world ENU to each vehicle's local NED.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence

import numpy as np

from gcs.hunt.controller import AttitudeCommand, Command, PositionCommand
from gcs.hunt.strategy import HunterState
from gcs.hunt.strategy import TargetState as HuntTarget
from protocol.payloads import Obstacle, VehicleTruth
from protocol.px4 import FlightMode, MainMode
from vehicle_emulator.commander import ACCEPTED
from vehicle_emulator.control import AttitudeSetpoint, TrajectorySetpoint
from vehicle_emulator.dynamics import STEP_S
from vehicle_emulator.params import ParamStore
from vehicle_emulator.vehicle import VehicleModel
from vehicle_emulator.world_coupling import WorldCoupling
from vehicle_emulator.world_link import WorldView
from world_emulator.world import TargetState, WorldDescription

log = logging.getLogger(__name__)

WORLD_TICK_S = 0.05  # the world process's 20 Hz
NAN = math.nan


class BackendError(RuntimeError):
    pass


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
        self.homes = [tuple(map(float, h)) for h in homes]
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
        self._next_world = 0.0
        self.world.tick(0.0)

    # ---- time ---------------------------------------------------------------------------
    def now(self) -> float:
        return self._t

    async def advance(self, dt: float) -> None:
        for _ in range(max(1, int(round(dt / STEP_S)))):
            self._step()

    def _step(self) -> None:
        for sysid, v in self.vehicles.items():
            c = self.couplings[sysid]
            v.step(c.external_force(v))
            c.after_step(v)
            v.commander.take_events()
        self._t += STEP_S
        if self._t + 1e-9 >= self._next_world:
            self._next_world += WORLD_TICK_S
            self.world.tick(self._t)

    def check(self) -> None:
        """Nothing can die in-process."""

    # ---- what the GCS sees ------------------------------------------------------------
    def _enu(self, sysid: int, v: VehicleModel) -> tuple[np.ndarray, np.ndarray]:
        e, n = self.homes[sysid - 1]
        x, y, z = v.state.position
        vx, vy, vz = v.state.velocity
        return np.array([e + y, n + x, -z]), np.array([vy, vx, -vz])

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

    def modes(self) -> dict[int, str]:
        return {s: v.commander.mode.name.lower() for s, v in self.vehicles.items()}

    def truth(self) -> dict[int, VehicleTruth]:
        return dict(self.world.truths)

    # ---- commands -----------------------------------------------------------------------
    def command(self, commands: Mapping[int, Command]) -> None:
        for sysid, cmd in commands.items():
            v = self.vehicles[sysid]
            e, n = self.homes[sysid - 1]
            if isinstance(cmd, PositionCommand):
                p, vel, acc = cmd.position, cmd.velocity, cmd.acceleration
                yaw = NAN if cmd.yaw is None else (math.pi / 2 - cmd.yaw)
                sp = TrajectorySetpoint(
                    (float(p[1] - n), float(p[0] - e), float(-p[2])),
                    (float(vel[1]), float(vel[0]), float(-vel[2])),
                    (float(acc[1]), float(acc[0]), float(-acc[2])),
                    yaw,
                )
                v.offboard_setpoint(sp)
            elif isinstance(cmd, AttitudeCommand):
                q = tuple(float(c) for c in cmd.q_ned)
                v.offboard_setpoint(AttitudeSetpoint(q, float(cmd.thrust)))

    async def takeoff_all(self, altitude: float, timeout: float = 30.0) -> None:
        for sysid, v in self.vehicles.items():
            v.set_param("MIS_TAKEOFF_ALT", altitude)
            if v.commander.arm(v.state, v.now) != ACCEPTED:
                raise BackendError(f"vehicle {sysid}: arming refused")
            if v.commander.takeoff(v.state, v.now, NAN, 0.0) != ACCEPTED:
                raise BackendError(f"vehicle {sysid}: takeoff refused")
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
                raise BackendError(f"vehicle {sysid}: offboard refused")

    async def land_all(self, timeout: float = 60.0) -> None:
        for v in self.vehicles.values():
            if v.commander.armed:
                v.commander.land(v.state, v.now)
        await self._until(
            lambda: not any(v.commander.armed for v in self.vehicles.values()), timeout, "landing"
        )

    async def _until(self, done, timeout: float, what: str) -> None:
        end = self._t + timeout
        while not done():
            if self._t >= end:
                raise BackendError(f"{what} not done within {timeout:.0f} s")
            self._step()

    async def close(self) -> None:
        pass
