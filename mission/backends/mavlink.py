"""SITL backend: real vehicle processes over MAVLink, the world over zenoh.

The launcher hosts the zenoh router and starts the world and the vehicles
(``--external``: only the world; the vehicles already run, e.g. PX4 SITL).
The GCS side is the Fleet (MAVLink) and the Picture (zenoh), exactly as it
would fly real vehicles. Simulation truth is read here, for the report
only; the GCS never sees it.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import zenoh

from gcs.fleet import Fleet, WaitTimeout
from gcs.hunt.controller import AttitudeCommand, Command, PositionCommand
from gcs.hunt.strategy import HunterState
from gcs.hunt.strategy import TargetState as HuntTarget
from gcs.picture import Picture
from mission.backends.launcher import Launcher, LaunchError
from mission.scenario import Scenario
from protocol import keys
from protocol.mavlink import mavlink
from protocol.payloads import Obstacle, PayloadError, VehicleTruth, decode
from protocol.px4 import FlightMode

log = logging.getLogger(__name__)

CONNECT_TIMEOUT_S = 30.0  # wall: processes start, sockets bind, first heartbeats

# What the hunt needs of each vehicle's telemetry (Hz, simulation time), asked for with
# SET_MESSAGE_INTERVAL at connect, as MAVSDK's set_rate_* does. PX4's onboard defaults
# (ATTITUDE 100, GLOBAL_POSITION_INT 50, ...) would have the GCS spend most of its time
# decoding frames it never reads; position comes faster instead, for the controllers.
GCS_MESSAGE_RATES = {
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 50.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 5.0,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 2.0,
    mavlink.MAVLINK_MSG_ID_ALTITUDE: 1.0,
}


class TruthRecorder:
    """Latest simulation truth per vehicle (for metrics: downwash exposure, collisions)."""

    def __init__(self, session: zenoh.Session, arena: str) -> None:
        self._lock = threading.Lock()
        self._raw: dict[str, bytes] = {}  # latest payload per key, decoded only when asked
        self._sub = session.declare_subscriber(keys.truth_selector(arena), self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self._raw[str(sample.key_expr)] = sample.payload.to_bytes()

    def snapshot(self) -> dict[int, VehicleTruth]:
        with self._lock:
            raw = list(self._raw.values())
        out = {}
        for data in raw:
            try:
                truth = decode(data, VehicleTruth)
            except PayloadError:
                continue
            out[truth.sysid] = truth
        return out

    def close(self) -> None:
        self._sub.undeclare()


class SitlBackend:
    def __init__(
        self,
        scenario: Scenario,
        launcher: Launcher,
        fleet: Fleet,
        picture: Picture,
        truth: TruthRecorder,
    ) -> None:
        self.scenario = scenario
        self.launcher = launcher
        self.fleet = fleet
        self.picture = picture
        self.truth_recorder = truth
        self.k = scenario.speed_factor
        self.sysids = tuple(scenario.sysids)
        self._next_wall = asyncio.get_running_loop().time()
        self._now = 0.0
        self._offsets: dict[int, float] = {}
        self._linked: dict[int, bool] = {}
        self._last: dict[int, HunterState] = {}

    @classmethod
    async def start(
        cls,
        scenario: Scenario,
        out_dir: Path,
        *,
        external: bool = False,
        connections: Sequence[str] = (),
    ) -> SitlBackend:
        launcher = Launcher(out_dir / "logs", scenario.arena.name, scenario.speed_factor)
        fleet = None
        try:
            launcher.start_router()
            launcher.start_world(_world_dict(scenario))
            if not external:
                for i, home in enumerate(scenario.vehicles.homes):
                    launcher.start_vehicle(i, home, dict(scenario.vehicles.params))
            if connections:
                conns: dict | None = {i + 1: c for i, c in enumerate(connections)}
                fleet = Fleet(conns, speed_factor=scenario.speed_factor, tlog_dir=out_dir / "tlogs")
            else:
                fleet = Fleet(
                    count=scenario.vehicles.count,
                    speed_factor=scenario.speed_factor,
                    tlog_dir=out_dir / "tlogs",
                )
            await fleet.start()
            await _wait_connected(fleet, launcher)
            picture = Picture(
                launcher.router, scenario.arena.name, speed_factor=scenario.speed_factor
            )
            truth = TruthRecorder(launcher.router, scenario.arena.name)
            backend = cls(scenario, launcher, fleet, picture, truth)
            await backend._wait_picture()
            return backend
        except BaseException:
            if fleet is not None:
                await fleet.close()
            launcher.stop()
            raise

    async def _wait_picture(self, timeout: float = 10.0) -> None:
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout
        while self.picture.snapshot().target() is None:
            self.launcher.check()
            if loop.time() > end:
                raise LaunchError("the world published no target within 10 s")
            await asyncio.sleep(0.02)

    # ---- time -----------------------------------------------------------------------------
    # The hunt runs on the vehicles' clock, not the GCS's wall clock: simulation time is the
    # slowest linked vehicle's time since boot (from its telemetry), each vehicle aligned once
    # when first seen and again when its link comes back. A vehicle process that the machine
    # starves for a moment then holds the GCS back instead of seeing its setpoints race ahead.
    def now(self) -> float:
        t = self._vehicle_clock()
        if t is not None:
            self._now = max(self._now, t)
        return self._now

    def _vehicle_clock(self) -> float | None:
        times = []
        for sysid, st in self.fleet.states.items():
            linked = st.connected and st.vehicle_time_s is not None
            if linked and (sysid not in self._offsets or not self._linked.get(sysid, False)):
                self._offsets[sysid] = st.vehicle_time_s - self._now  # (re)align
            self._linked[sysid] = linked
            if linked:
                times.append(st.vehicle_time_s - self._offsets[sysid])
        return min(times) if times else None

    def _slowest(self):
        best, best_t = None, None
        for sysid, st in self.fleet.states.items():
            if self._linked.get(sysid) and st.vehicle_time_s is not None:
                t = st.vehicle_time_s - self._offsets[sysid]
                if best_t is None or t < best_t:
                    best, best_t = self.fleet[sysid], t
        return best

    async def advance(self, dt: float) -> None:
        """Let dt simulation seconds pass on the vehicles' clock."""
        loop = asyncio.get_running_loop()
        target = self._now + dt
        self._next_wall = max(self._next_wall + dt / self.k, loop.time())
        await asyncio.sleep(max(self._next_wall - loop.time(), 0.0))
        give_up = loop.time() + 2.0  # wall: every vehicle silent means the link checks act
        while self.now() < target - 1e-6 and loop.time() < give_up:
            slowest = self._slowest()
            if slowest is None:
                await asyncio.sleep(dt / self.k)
                continue
            with contextlib.suppress(WaitTimeout):
                await slowest.next_state(timeout=max(dt, 0.05))
        self._next_wall = max(self._next_wall, loop.time() - dt / self.k)

    def check(self) -> None:
        self.launcher.check()

    # ---- the GCS's view --------------------------------------------------------------------
    def hunters(self) -> list[HunterState]:
        states = self.fleet.states
        out = []
        for sysid in self.sysids:
            s = states[sysid]
            if s.position is not None and s.velocity is not None and s.connected:
                self._last[sysid] = HunterState(sysid, s.position, s.velocity, in_air=s.in_air)
            if sysid not in self._last:
                raise LaunchError(f"vehicle {sysid} has no position yet")
            out.append(self._last[sysid])
        return out

    def linked(self) -> dict[int, bool]:
        return {s: st.connected for s, st in self.fleet.states.items()}

    def target(self) -> HuntTarget | None:
        view = self.picture.snapshot().target()
        if view is None or view.stale:
            return None
        return HuntTarget(np.array(view.estimate()), np.array(view.velocity))

    def obstacles(self) -> tuple[Obstacle, ...]:
        return tuple(o.estimate() for o in self.picture.snapshot().obstacles)

    def modes(self) -> dict[int, str]:
        return {
            s: (st.mode.name.lower() if st.mode is not None else "")
            for s, st in self.fleet.states.items()
        }

    def truth(self) -> dict[int, VehicleTruth]:
        return self.truth_recorder.snapshot()

    # ---- commands --------------------------------------------------------------------------
    def command(self, commands: Mapping[int, Command]) -> None:
        for sysid, cmd in commands.items():
            v = self.fleet[sysid]
            if isinstance(cmd, PositionCommand):
                v.set_position_target(
                    tuple(cmd.position), tuple(cmd.velocity), tuple(cmd.acceleration), cmd.yaw
                )
            elif isinstance(cmd, AttitudeCommand):
                v.set_attitude_target(tuple(cmd.q_ned), cmd.thrust)

    async def takeoff_all(self, altitude: float, timeout: float = 60.0) -> None:
        async def one(v):
            await v.arm()
            await v.takeoff(altitude)
            # Vehicles boot in Hold and Takeoff -> Hold can pass between two 1 Hz heartbeats:
            # done is in the air, at altitude, and in Hold.
            await v.wait_in_air(True, timeout=timeout)
            await v.wait_for(
                lambda s: (
                    s.mode == FlightMode.HOLD
                    and s.position is not None
                    and s.home is not None
                    and s.position[2] - s.home[2] > altitude - 0.3
                ),
                timeout,
                f"holding at {altitude:.1f} m after takeoff",
            )

        await asyncio.gather(*(one(v) for v in self.fleet))

    async def start_offboard_all(self) -> None:
        await asyncio.gather(*(v.start_offboard() for v in self.fleet))

    async def land_all(self, timeout: float = 60.0) -> None:
        async def one(v):
            v.stop_setpoints()
            if v.state.armed:
                await v.land()
                await v.wait_armed(False, timeout=timeout)

        await asyncio.gather(*(one(v) for v in self.fleet))

    async def close(self) -> None:
        try:
            self.picture.close()
            self.truth_recorder.close()
            await self.fleet.close()
        finally:
            self.launcher.stop()


async def _wait_connected(fleet: Fleet, launcher: Launcher) -> None:
    """Until every vehicle is ready, failing fast if a child dies (busy port, bad option)."""
    waiter = asyncio.ensure_future(fleet.wait_connected(timeout=CONNECT_TIMEOUT_S))
    try:
        while not waiter.done():
            launcher.check()
            await asyncio.wait({waiter}, timeout=0.05)
        waiter.result()
    finally:
        waiter.cancel()


def _world_dict(scenario: Scenario) -> dict:
    b = scenario.arena.bounds
    return {
        "bounds": {"lower": list(b.lower), "upper": list(b.upper)},
        "target": dict(scenario.target),
        "obstacles": [dict(o) for o in scenario.obstacles],
    }
