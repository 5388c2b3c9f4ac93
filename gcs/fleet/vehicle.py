"""One vehicle of the fleet: its link, live state, commands, parameters and setpoints.

Timing: command and parameter timeouts are wall seconds (3 tries x 0.5 s);
``wait_*`` timeouts and durations are simulation seconds (wall = sim / K),
except ``wait_connected`` (wall: processes start and networks connect in
wall time). Setpoint rates are simulation Hz.
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any

from protocol.mavlink import MAVLinkMessage, mavlink
from protocol.px4 import FlightMode

from . import frames
from .clock import SimClock
from .commands import CommandClient
from .config import FleetConfig
from .connection import ConnectionSpec
from .enums import MavResult, ParamType
from .errors import CommandError, CommandTimeout, NotReady, WaitTimeout
from .events import Connected, EventBus, LinkBack, LinkLost
from .frames import Quaternion, Vec3
from .link import MavlinkLink
from .liveness import LinkWatch
from .params import ParamClient, ParamValue
from .setpoints import (
    AttitudeTarget,
    PositionTarget,
    SetpointScheduler,
    attitude_target_message,
    position_target_message,
)
from .state import LandedState, VehicleState
from .telemetry import TelemetryTracker
from .tlog import TlogWriter

log = logging.getLogger(__name__)
M = mavlink
NAN = math.nan
FORCE_DISARM = 21196  # PX4's magic param2 for ARM_DISARM
OFFBOARD_STREAM_S = 1.0  # PX4: setpoints must stream > 1 s before OFFBOARD is accepted
OFFBOARD_MARGIN_S = 0.2
BOOTSTRAP_RETRY_S = 1.0  # wall s between rounds of origin/home requests
ORIGIN_ID = M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN
HOME_ID = M.MAVLINK_MSG_ID_HOME_POSITION


class VehicleHandle:
    """One vehicle of the fleet: its link, state, commands, parameters and setpoints."""

    def __init__(
        self,
        sysid: int,
        connection: ConnectionSpec,
        config: FleetConfig,
        clock: SimClock,
        scheduler: SetpointScheduler,
        bus: EventBus,
    ) -> None:
        self.sysid = sysid
        self.connection = connection
        self._cfg = config
        self._clock = clock
        self._scheduler = scheduler
        self._bus = bus
        self._tracker = TelemetryTracker(
            sysid, config.origin, bus.publish, statustext_history=config.statustext_history
        )
        self._clock_seen = 0.0  # loop time the vehicle's time since boot last moved
        self._link = MavlinkLink(
            connection,
            sysid,
            self._on_message,
            gcs_sysid=config.gcs_sysid,
            gcs_compid=config.gcs_compid,
            signing_key=config.signing_key,
        )
        self._watch = LinkWatch(clock.wall(config.link_timeout_s), self._lost, self._back)
        self.commands = CommandClient(
            sysid,
            self._link.send,
            gcs_sysid=config.gcs_sysid,
            gcs_compid=config.gcs_compid,
            target_compid=config.target_compid,
            timeout_s=config.command_timeout_s,
            tries=config.command_tries,
        )
        self.params = ParamClient(
            sysid,
            self._link.send,
            target_compid=config.target_compid,
            timeout_s=config.command_timeout_s,
            tries=config.command_tries,
        )
        self._waiters: list[asyncio.Future[None]] = []
        self._tasks: set[asyncio.Task] = set()
        self._stream_since_vt: float | None = None
        self._stream_since_wall: float | None = None
        self.tlog: TlogWriter | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    def __repr__(self) -> str:
        return f"VehicleHandle(sysid={self.sysid}, {self.connection})"

    # ---- lifecycle (driven by the Fleet) -------------------------------------
    async def open(self, tlog: TlogWriter | None = None) -> None:
        self._loop = asyncio.get_running_loop()
        self.tlog = self._link.tlog = tlog
        await self._link.open()

    def close(self) -> None:
        self._scheduler.stop(self.sysid)
        for t in self._tasks:
            t.cancel()
        self._watch.close()
        self._link.close()
        if self.tlog is not None:
            self.tlog.close()
        for fut in self._waiters:
            if not fut.done():
                fut.cancel()

    async def wait_closed(self) -> None:
        if self._tasks:
            await asyncio.gather(*self._tasks, return_exceptions=True)
        await self._link.wait_closed()

    def send_heartbeat(self) -> None:
        if self._link.remote is not None:
            self._link.send(
                M.MAVLink_heartbeat_message(
                    M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE, 3
                )
            )

    @property
    def tlog_path(self) -> Path | None:
        return self.tlog.path if self.tlog is not None else None

    @property
    def link_stats(self) -> dict[str, int]:
        return dict(self._link.stats)

    # ---- state ----------------------------------------------------------------
    @property
    def state(self) -> VehicleState:
        """A frozen snapshot (read it on the fleet's loop thread)."""
        hb_age = msg_age = None
        if self._loop is not None:
            now = self._loop.time()
            hb_age, msg_age = self._watch.heartbeat_age(now), self._watch.traffic_age(now)
        return self._tracker.snapshot(
            connected=self._watch.connected,
            link_lost=self._watch.lost,
            heartbeat_age_s=None if hb_age is None else self._clock.sim(hb_age),
            message_age_s=None if msg_age is None else self._clock.sim(msg_age),
        )

    @property
    def clock(self) -> tuple[bool, float | None, float]:
        """(connected, the vehicle's latest time since boot in s, the loop time it came):
        what a clock that follows the vehicles reads many times a tick, without building
        the whole ``state``."""
        return self._watch.connected, self._tracker.vehicle_time_s, self._clock_seen

    def _on_message(self, msg: MAVLinkMessage) -> None:
        now = self._loop.time() if self._loop is not None else 0.0
        self._watch.traffic(now)
        mid = msg.get_msgId()
        if msg.get_srcComponent() != self._cfg.target_compid:
            if mid == M.MAVLINK_MSG_ID_STATUSTEXT:
                self._tracker.handle(msg)
                self._notify()
            return
        if mid == M.MAVLINK_MSG_ID_HEARTBEAT and msg.type != M.MAV_TYPE_GCS:
            first = self._watch.last_heartbeat is None
            self._watch.heartbeat(now)
            if first:
                log.info("vehicle %d connected on %s", self.sysid, self.connection)
                self._bus.publish(Connected(self.sysid))
                self._spawn(self._bootstrap())
        elif mid == M.MAVLINK_MSG_ID_COMMAND_ACK:
            self.commands.handle_ack(msg)
        elif mid == M.MAVLINK_MSG_ID_PARAM_VALUE:
            self.params.handle_param_value(msg)
        vehicle_time = self._tracker.vehicle_time_s
        if self._tracker.handle(msg):
            self._notify()
        if self._tracker.vehicle_time_s != vehicle_time:
            self._clock_seen = now

    def _lost(self, silent_wall: float) -> None:
        silent = self._clock.sim(silent_wall)
        log.warning("vehicle %d: link lost (no heartbeat for %.1f s)", self.sysid, silent)
        self._bus.publish(LinkLost(self.sysid, silent))
        self._notify()

    def _back(self, outage_wall: float) -> None:
        outage = self._clock.sim(outage_wall)
        log.warning("vehicle %d: link back after %.1f s", self.sysid, outage)
        self._bus.publish(LinkBack(self.sysid, outage))

    def _notify(self) -> None:
        if self._waiters:
            waiters, self._waiters = self._waiters, []
            for fut in waiters:
                if not fut.done():
                    fut.set_result(None)

    def _spawn(self, coro: Coroutine[Any, Any, Any]) -> None:
        task = asyncio.get_running_loop().create_task(coro)
        self._tasks.add(task)
        task.add_done_callback(self._task_done)

    def _task_done(self, task: asyncio.Task) -> None:
        self._tasks.discard(task)
        if not task.cancelled() and task.exception() is not None:
            log.error("vehicle %d: background task failed", self.sysid, exc_info=task.exception())

    async def _bootstrap(self) -> None:
        """Stream rates, then GPS_GLOBAL_ORIGIN and HOME_POSITION until both are known."""
        for msg_id, hz in self._cfg.message_rates:
            try:
                await self.set_message_rate(msg_id, hz)
            except CommandError as e:
                log.warning("%s", e)
        origin_supported = True
        t = self._tracker

        def known() -> bool:
            return (t.frame_from_origin is not None or not origin_supported) and (
                t.home_ned is not None
            )

        while not known():
            wanted = []
            if origin_supported and t.frame_from_origin is None:
                wanted.append(ORIGIN_ID)
            if t.home_ned is None:
                wanted.append(HOME_ID)
            for msg_id in wanted:
                try:
                    result = await self.request_message(msg_id, check=False)
                except CommandTimeout:
                    continue
                if msg_id == ORIGIN_ID and result in (MavResult.DENIED, MavResult.UNSUPPORTED):
                    origin_supported = False
                    log.info("vehicle %d: no GPS_GLOBAL_ORIGIN; frame from home", self.sysid)
            loop = asyncio.get_running_loop()
            await self._until(lambda _s: known(), loop.time() + BOOTSTRAP_RETRY_S)

    # ---- waiting ----------------------------------------------------------------
    async def _next_update(self, deadline: float) -> bool:
        """Wait for the next state change; False once the wall deadline has passed."""
        loop = asyncio.get_running_loop()
        if loop.time() >= deadline:
            return False
        fut = loop.create_future()
        self._waiters.append(fut)
        try:
            async with asyncio.timeout_at(deadline):
                await fut
            return True
        except TimeoutError:
            return False
        finally:
            if fut in self._waiters:
                self._waiters.remove(fut)

    async def _until(
        self, predicate: Callable[[VehicleState], bool], deadline: float
    ) -> VehicleState | None:
        while True:
            s = self.state
            if predicate(s):
                return s
            if not await self._next_update(deadline):
                s = self.state
                return s if predicate(s) else None

    async def wait_for(
        self,
        predicate: Callable[[VehicleState], bool],
        timeout: float,
        what: str = "in the awaited state",
    ) -> VehicleState:
        """The first state satisfying predicate; WaitTimeout after ``timeout`` sim s."""
        loop = asyncio.get_running_loop()
        s = await self._until(predicate, loop.time() + self._clock.wall(timeout))
        if s is None:
            raise WaitTimeout(self.sysid, what, timeout, self.state.summary())
        return s

    async def next_state(self, timeout: float = 5.0) -> VehicleState:
        """The state after the next telemetry update (to drive a loop by telemetry)."""
        loop = asyncio.get_running_loop()
        if not await self._next_update(loop.time() + self._clock.wall(timeout)):
            raise WaitTimeout(self.sysid, "updated", timeout, self.state.summary())
        return self.state

    async def wait_connected(self, timeout: float = 15.0, *, ready: bool = True) -> VehicleState:
        """Heartbeat seen (and, if ready, world position and home known); wall seconds."""
        loop = asyncio.get_running_loop()
        s = await self._until(
            (lambda s: s.ready) if ready else (lambda s: s.connected), loop.time() + timeout
        )
        if s is None:
            raise WaitTimeout(
                self.sysid, "ready" if ready else "connected", timeout, self.state.summary()
            )
        return s

    async def wait_mode(self, mode: FlightMode, timeout: float = 10.0) -> VehicleState:
        return await self.wait_for(lambda s: s.mode == mode, timeout, f"in mode {mode.name}")

    async def wait_armed(self, armed: bool = True, timeout: float = 10.0) -> VehicleState:
        return await self.wait_for(
            lambda s: s.armed == armed, timeout, "armed" if armed else "disarmed"
        )

    async def wait_in_air(self, in_air: bool = True, timeout: float = 20.0) -> VehicleState:
        if in_air:
            return await self.wait_for(lambda s: s.in_air, timeout, "in air")
        return await self.wait_for(
            lambda s: s.landed_state == LandedState.ON_GROUND, timeout, "on the ground"
        )

    async def wait_position(
        self, target_enu: Vec3, radius: float = 0.2, timeout: float = 30.0
    ) -> VehicleState:
        """Within ``radius`` m of a world ENU point."""
        return await self.wait_for(
            lambda s: s.position is not None and math.dist(s.position, target_enu) <= radius,
            timeout,
            f"within {radius:g} m of {tuple(round(c, 3) for c in target_enu)}",
        )

    async def wait_vehicle_time(self, seconds: float) -> VehicleState:
        """Let ``seconds`` of the vehicle's own simulation time pass (read from its telemetry)."""
        t0 = self.state.vehicle_time_s
        if t0 is None:
            await asyncio.sleep(self._clock.wall(seconds))  # nothing to read time from yet
            return self.state
        return await self.wait_for(
            lambda s: s.vehicle_time_s is not None and s.vehicle_time_s >= t0 + seconds,
            max(2.0 * seconds, seconds + 5.0),
            f"{seconds:g} s further in its time",
        )

    # ---- commands ----------------------------------------------------------------
    async def command_long(self, command: int, *params: float, check: bool = True) -> MavResult:
        return await self.commands.command_long(command, params, check=check)

    async def request_message(self, msg_id: int, *, check: bool = True) -> MavResult:
        return await self.command_long(
            M.MAV_CMD_REQUEST_MESSAGE, msg_id, 0, 0, 0, 0, 0, 0, check=check
        )

    async def set_message_rate(self, msg_id: int, rate_hz: float) -> MavResult:
        """SET_MESSAGE_INTERVAL in simulation Hz; 0 stops the stream."""
        interval_us = -1.0 if rate_hz <= 0 else 1e6 / rate_hz
        return await self.command_long(
            M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us, 0, 0, 0, 0, 0
        )

    async def arm(self) -> None:
        await self.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0)
        # Arming sets home: fetch the new one now rather than at the next 0.5 Hz update.
        self._spawn(self._refresh_home())

    async def _refresh_home(self) -> None:
        try:
            await self.request_message(HOME_ID)
        except CommandError as e:
            log.debug("%s", e)

    async def disarm(self, force: bool = False) -> None:
        """Refused in the air (TEMPORARILY_REJECTED) unless forced: force stops the motors."""
        await self.command_long(
            M.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM if force else 0, 0, 0, 0, 0, 0
        )

    async def takeoff(self, altitude_m: float) -> None:
        """Climb to ``altitude_m`` above home (sent as AMSL altitude, NAV_TAKEOFF param7)."""
        home_alt = self._tracker.home_alt_amsl
        if home_alt is None:
            raise NotReady(self.sysid, "home position unknown: wait_connected() first")
        if not (math.isfinite(altitude_m) and altitude_m > 0):
            raise ValueError(f"takeoff altitude must be positive, got {altitude_m}")
        await self.command_long(
            M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, home_alt + altitude_m
        )

    async def land(self) -> None:
        await self.command_long(M.MAV_CMD_NAV_LAND)

    async def rtl(self) -> None:
        await self.command_long(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    async def hold(self) -> None:
        await self.set_mode(FlightMode.HOLD)

    async def set_mode(self, mode: FlightMode, *, check: bool = True) -> MavResult:
        return await self.command_long(
            M.MAV_CMD_DO_SET_MODE,
            M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            mode.main,
            mode.sub,
            check=check,
        )

    async def goto(self, position_enu: Vec3, yaw_enu: float | None = None) -> None:
        """DO_REPOSITION (COMMAND_INT, AMSL) to a world ENU point; the vehicle holds there.

        Yaw goes in param4 in radians, as PX4's navigator reads it (the MAVLink
        spec says degrees; PX4 and MAVSDK use radians).
        """
        lat, lon, alt = frames.world_to_global(self._cfg.origin, position_enu)
        yaw = frames.yaw_to_local(yaw_enu) if yaw_enu is not None else NAN
        await self.commands.command_int(
            M.MAV_CMD_DO_REPOSITION,
            M.MAV_FRAME_GLOBAL,
            (-1.0, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0.0, yaw),
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            alt,
        )

    # ---- offboard -------------------------------------------------------------------
    def set_position_target(
        self,
        pos_enu: Vec3 | None,
        vel_enu: Vec3 | None = None,
        acc_enu: Vec3 | None = None,
        yaw_enu: float | None = None,
    ) -> None:
        """Stream a world ENU trajectory setpoint (position_rate_hz) until replaced/stopped."""
        frame = self._tracker.local_frame
        if frame is None:
            raise NotReady(self.sysid, "local frame unknown: wait_connected() first")
        target = PositionTarget(
            _vec(pos_enu), _vec(vel_enu), _vec(acc_enu), None if yaw_enu is None else float(yaw_enu)
        )
        msg = position_target_message(target, frame, self.sysid, self._cfg.target_compid)
        self._stream(msg, self._cfg.position_rate_hz)

    def set_attitude_target(self, q_ned: Quaternion, thrust: float) -> None:
        """Stream attitude (body FRD in NED, w x y z) + thrust 0..1 at attitude_rate_hz."""
        target = AttitudeTarget(tuple(float(c) for c in q_ned), float(thrust))  # type: ignore[arg-type]
        msg = attitude_target_message(target, self.sysid, self._cfg.target_compid)
        self._stream(msg, self._cfg.attitude_rate_hz)

    def _stream(self, msg: MAVLinkMessage, rate_hz: float) -> None:
        if not self._scheduler.active(self.sysid):
            self._stream_since_vt = self._tracker.vehicle_time_s
            self._stream_since_wall = asyncio.get_running_loop().time()
        self._scheduler.set(self.sysid, msg, self._clock.period(rate_hz), self._link.send)

    def stop_setpoints(self) -> None:
        """Stop streaming; in OFFBOARD the vehicle's offboard-loss failsafe follows."""
        self._scheduler.stop(self.sysid)
        self._stream_since_vt = self._stream_since_wall = None

    @property
    def setpoint_active(self) -> bool:
        return self._scheduler.active(self.sysid)

    def setpoint_send_times(self) -> tuple[float, ...]:
        """Wall send times (loop clock) of the recent setpoints, for timing measurements."""
        return tuple(self._scheduler.send_times.get(self.sysid, ()))

    async def start_offboard(self, tries: int = 5) -> None:
        """Switch to OFFBOARD once the running setpoint stream is > 1 s old (simulation).

        Retries on TEMPORARILY_REJECTED (0.5 s of vehicle time apart).
        """
        if not self.setpoint_active:
            raise NotReady(
                self.sysid, "no setpoint stream: call set_position_target/set_attitude_target first"
            )
        need = OFFBOARD_STREAM_S + OFFBOARD_MARGIN_S
        if self._stream_since_vt is not None:
            t0 = self._stream_since_vt
            await self.wait_for(
                lambda s: s.vehicle_time_s is not None and s.vehicle_time_s >= t0 + need,
                need + 5.0,
                "streamed long enough for offboard",
            )
        elif self._stream_since_wall is not None:
            loop = asyncio.get_running_loop()
            delay = self._stream_since_wall + self._clock.wall(need) - loop.time()
            if delay > 0:
                await asyncio.sleep(delay)  # a deadline; no vehicle time to wait on
        for _ in range(tries):
            result = await self.set_mode(FlightMode.OFFBOARD, check=False)
            if result == MavResult.ACCEPTED:
                return
            if result != MavResult.TEMPORARILY_REJECTED:
                raise CommandError(self.sysid, M.MAV_CMD_DO_SET_MODE, result)
            await self.wait_vehicle_time(0.5)
        raise CommandError(
            self.sysid, M.MAV_CMD_DO_SET_MODE, MavResult.TEMPORARILY_REJECTED, f"{tries} tries"
        )

    # ---- parameters ---------------------------------------------------------------
    async def get_param(self, name: str) -> ParamValue:
        return await self.params.get(name)

    async def set_param(
        self, name: str, value: float, param_type: ParamType | None = None
    ) -> ParamValue:
        """Set and verify (ParamError if the vehicle stores anything else)."""
        return await self.params.set(name, value, param_type)


def _vec(v) -> Vec3 | None:
    if v is None:
        return None
    out = tuple(float(c) for c in v)
    if len(out) != 3:
        raise ValueError(f"expected 3 components, got {len(out)}")
    return out


__all__ = ["VehicleHandle"]
