"""The MAVLink backend: vehicles over MAVLink (emulator processes, PX4 SITL, hardware), the
picture over zenoh.

It flies what is already there: a :class:`~gcs.fleet.Fleet` of connected
vehicles and a zenoh session with the world on it. Who started those is not
its business: :func:`mission.run.open_backend` launches the SITL processes with
a :class:`~mission.backends.launcher.Launcher` (or only the world, for
``--external`` vehicles) and hands the launcher in so that :meth:`check` sees a
process die. The GCS side is exactly what would fly real vehicles. Simulation
truth is read here for the report only; the hunt never sees it.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
from collections.abc import Awaitable, Callable, Mapping, Sequence

import numpy as np
import zenoh

from gcs.fleet import (
    ArmedChanged,
    CommandError,
    Fleet,
    FleetError,
    FleetEvent,
    LandedState,
    LandedStateChanged,
    LinkBack,
    LinkLost,
    MavResult,
    ModeChanged,
    StatusText,
    VehicleHandle,
    VehicleState,
    WaitTimeout,
)
from gcs.hunt.controller import AttitudeCommand, Command, PositionCommand
from gcs.hunt.strategy import HunterState, TargetState
from gcs.picture import Picture
from gcs.publication import StatePublisher
from mission.backends.contract import (
    BackendEvent,
    BackendUnsupported,
    CommandOutcome,
    Fault,
    PictureStatus,
    VehicleCommand,
    VehicleStatus,
)
from mission.backends.launcher import Launcher
from mission.errors import RunFault, UserError, VehicleFault
from protocol import keys
from protocol.gcs_state import MoveTarget, encode_move_target
from protocol.mavlink import mavlink
from protocol.payloads import Obstacle, PayloadError, VehicleTruth, decode
from protocol.px4 import FlightMode

log = logging.getLogger(__name__)

CONNECT_TIMEOUT_S = 30.0  # wall: processes start, sockets bind, first heartbeats
PICTURE_TIMEOUT_S = 10.0  # wall: the world's first target
FORCE_DISARM = 21196.0

# Phase commands are resent until the vehicle's state shows them done, within a budget of
# simulation seconds per kind (MAVSDK's 3 x 0.5 s gives up on a lossy radio link).
COMMAND_BUDGET_S = {"arm": 20.0, "takeoff": 20.0, "offboard": 20.0, "land": 30.0}
ENSURE_FIRST_WAIT_S = 1.5  # simulation s for the state to show a command; doubles, capped
ENSURE_MAX_WAIT_S = 6.0
RETRYABLE = (MavResult.TEMPORARILY_REJECTED, MavResult.IN_PROGRESS)
GONE_AFTER_S = 6.0  # simulation s of lost link during a phase command: the vehicle is gone


class VehicleGone(VehicleFault):
    """A vehicle's link stayed lost during a phase: the others go on without it."""

# The vehicles' clock against the speed factor, over windows of wall time: below the warn
# ratio it is a fault in the report; below the stop ratio for that many windows the run ends.
PACE_WINDOW_S = 2.0
PACE_WARN_RATIO = 0.8
PACE_STOP_RATIO = 0.4
PACE_STOP_WINDOWS = 5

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
    mavlink.MAVLINK_MSG_ID_HIGHRES_IMU: 0.0,  # PX4 onboard: 50 Hz; the hunt reads no IMU
}

_LANDED = {
    LandedState.UNDEFINED: "undefined",
    LandedState.ON_GROUND: "on_ground",
    LandedState.IN_AIR: "in_air",
    LandedState.TAKEOFF: "takeoff",
    LandedState.LANDING: "landing",
}


EXTRAPOLATE_MAX_S = 0.1  # simulation s a position is moved along its velocity at most
# simulation s the clock is read on the wall clock past the vehicles' last one: a little
# more than LOCAL_POSITION_NED's period (GCS_MESSAGE_RATES)
CLOCK_LEAD_MAX_S = 0.025


def at_clock(
    position: np.ndarray,
    velocity: np.ndarray,
    sampled_t: float,
    t: float,
    max_gap: float = EXTRAPOLATE_MAX_S,
) -> np.ndarray:
    """``position``, measured at ``sampled_t`` while moving at ``velocity``, at time ``t`` (the
    same clock; earlier or later). The gap is clipped to ``max_gap``: a quiet link is not
    dead-reckoned further."""
    gap = min(max(t - sampled_t, -max_gap), max_gap)
    return np.asarray(position, dtype=float) + gap * np.asarray(velocity, dtype=float)


class TruthFeed:
    """Latest simulation truth per vehicle, from the vehicles' zenoh truth keys."""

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


class MavlinkBackend:
    """A connected Fleet and the zenoh picture, behind the backend contract.

    Build it with :meth:`connect`; ``launcher`` (optional) owns the processes
    of the run and is stopped by :meth:`close`.
    """

    def __init__(
        self,
        fleet: Fleet,
        picture: Picture,
        truth: TruthFeed | None,
        *,
        speed_factor: float,
        sysids: Sequence[int],
        launcher: Launcher | None = None,
        target_id: str | None = None,
        world_control: tuple[zenoh.Session, str] | None = None,
    ) -> None:
        self.fleet = fleet
        self.target_id = target_id  # the target to follow; None: the freshest one
        self._world_control = world_control  # (session, arena) to move a simulated target
        self.picture_feed = picture
        self.truth_feed = truth
        self.launcher = launcher
        self.k = speed_factor
        self.sysids = tuple(sysids)
        self._now = 0.0
        self._next_tick = 0.0  # the simulation time the last advance() waited for
        self._offsets: dict[int, float] = {}
        self._linked: dict[int, bool] = {}
        self._last: dict[int, HunterState] = {}
        self._events = fleet.events()
        self._pace_mark: tuple[float, float] | None = None  # (wall, simulation) s
        self._slow_windows = 0
        self._pending_faults: list[Fault] = []
        self._stop_reason: str | None = None
        # the GCS's state for watchers (`uav-hunt console --attach`), set by connect()
        self.state_publisher: StatePublisher | None = None

    @classmethod
    async def connect(
        cls,
        fleet: Fleet,
        session: zenoh.Session,
        arena: str,
        *,
        speed_factor: float,
        launcher: Launcher | None = None,
        target_id: str | None = None,
        max_target_speed: float | None = None,
    ) -> MavlinkBackend:
        """Start the fleet, wait for every vehicle and the world's first target.

        ``target_id`` is the target to follow (others are ignored) and
        ``max_target_speed`` how fast it can move: faster jumps are dropped as
        implausible (a rogue publisher), see :class:`gcs.picture.PictureState`.
        """
        try:
            await fleet.start()
        except FleetError as e:  # a GCS port in use, a bad address
            raise UserError(str(e)) from None
        await _wait_connected(fleet, launcher)
        picture = Picture(
            session, arena, speed_factor=speed_factor, max_target_speed=max_target_speed
        )
        truth = TruthFeed(session, arena)
        sysids = sorted(v.sysid for v in fleet)
        backend = cls(
            fleet,
            picture,
            truth,
            speed_factor=speed_factor,
            sysids=sysids,
            launcher=launcher,
            target_id=target_id,
            world_control=(session, arena) if launcher is not None else None,
        )
        backend.state_publisher = StatePublisher(session, arena)
        try:
            await backend._wait_picture()
        except BaseException:
            backend.state_publisher.close()
            raise
        return backend

    @property
    def zenoh_endpoint(self) -> str | None:
        """Where a watcher connects: the router this run hosts (None: not ours)."""
        return self.launcher.endpoint if self.launcher is not None else None

    async def _wait_picture(self) -> None:
        loop = asyncio.get_running_loop()
        end = loop.time() + PICTURE_TIMEOUT_S
        while self.picture_feed.snapshot().target(self.target_id) is None:
            if self.launcher is not None:
                self.launcher.check()
            if loop.time() > end:
                raise UserError(
                    f"the world published no target within {PICTURE_TIMEOUT_S:g} s"
                )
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
        steady, joining = [], []
        for sysid, (connected, vt, _) in self.fleet.clocks.items():
            linked = connected and vt is not None
            if vt is not None and linked:
                if self._linked.get(sysid, False):
                    steady.append(vt - self._offsets[sysid])
                else:
                    joining.append((sysid, vt))
            self._linked[sysid] = linked
        # A vehicle first seen, or back from a lost link, joins at the clock the others
        # keep now (their slowest), so that it neither stalls nor rushes the clock.
        now = max(self._now, min(steady)) if steady else self._now
        for sysid, vt in joining:
            self._offsets[sysid] = vt - now
            steady.append(now)
        return min(steady) if steady else None

    def _slowest(self) -> VehicleHandle | None:
        best, best_t = None, None
        for sysid, (_, vt, _) in self.fleet.clocks.items():
            if self._linked.get(sysid) and vt is not None:
                t = vt - self._offsets[sysid]
                if best_t is None or t < best_t:
                    best, best_t = self.fleet[sysid], t
        return best

    def _lead_clock(self, wall: float) -> float | None:
        """The slowest linked vehicle's clock read on the wall clock (x K) since its last
        frame came, at most :data:`CLOCK_LEAD_MAX_S` past that frame; None: none linked."""
        lead = None
        for sysid, (connected, vt, seen) in self.fleet.clocks.items():
            if connected and vt is not None and self._linked.get(sysid, False):
                ran_on = min(max(wall - seen, 0.0) * self.k, CLOCK_LEAD_MAX_S)
                t = vt - self._offsets[sysid] + ran_on
                lead = t if lead is None else min(lead, t)
        return lead

    def flown_while_computing(self, wall_s: float) -> float:
        return max(wall_s, 0.0) * self.k

    async def advance(self, dt: float) -> None:
        """Ticks on an absolute schedule of the vehicles' clock: ``dt`` after the time the
        last advance waited for, unless that is a tick or more behind (the GCS was late:
        skip, do not burst).

        The clock comes in steps of the telemetry's period (20 ms at 50 Hz). Between two
        steps it is read on the wall clock (x K) from when the last step was seen, at most
        :data:`CLOCK_LEAD_MAX_S` past it: a tick comes on time, not at the next telemetry
        frame (50 ms ticks would come 40 or 60 ms apart, and a capture hold be counted up
        to a frame late), and vehicles that fall behind still hold the GCS back."""
        loop = asyncio.get_running_loop()
        behind = self._now - self._next_tick >= dt
        target = self._next_tick = (self._now if behind else self._next_tick) + dt
        await asyncio.sleep(0)  # a late GCS still lets the loop read what came meanwhile
        give_up = loop.time() + 2.0  # wall: every vehicle silent means the link checks act
        while self.now() < target - 1e-6 and loop.time() < give_up:
            lead = self._lead_clock(loop.time())
            if lead is not None and lead >= target - 1e-6:
                self._now = target
                break
            slowest = self._slowest()
            if slowest is None:
                await asyncio.sleep(dt / self.k)
                continue
            wait = max(dt, 0.05)  # simulation s: for the next frame
            if lead is not None and target - self._now <= CLOCK_LEAD_MAX_S:
                wait = max(target - lead, 1e-4)  # or until the tick is due, if sooner
            with contextlib.suppress(WaitTimeout):
                await slowest.next_state(timeout=wait)
        self._watch_pace(loop.time())

    def _watch_pace(self, wall: float) -> None:
        """Say when the vehicles' clock falls behind the speed factor (the machine cannot
        hold it); the GCS already slows down with them, but a vehicle starved of CPU flies
        its control loop late. Far behind for long: the run stops rather than fly on."""
        if self._pace_mark is None:
            self._pace_mark = (wall, self._now)
            return
        wall0, sim0 = self._pace_mark
        if wall - wall0 < PACE_WINDOW_S:
            return
        held = (self._now - sim0) / (wall - wall0)
        self._pace_mark = (wall, self._now)
        ratio = held / self.k
        if ratio >= PACE_WARN_RATIO:
            self._slow_windows = 0
            return
        self._slow_windows += 1
        if self._slow_windows == 1 or self._slow_windows % 10 == 0:
            self._pending_faults.append(
                Fault(
                    "clock_behind",
                    self._now,
                    None,
                    f"the vehicles hold {held:.1f}x of speed {self.k:g}x "
                    "(the machine cannot keep up: use a lower --speed)",
                )
            )
        if ratio < PACE_STOP_RATIO and self._slow_windows >= PACE_STOP_WINDOWS:
            self._stop_reason = (
                f"the vehicles held only {held:.1f}x of speed {self.k:g}x for "
                f"{self._slow_windows * PACE_WINDOW_S:.0f} s: stopping rather than fly on "
                "(use a lower --speed)"
            )

    def check(self) -> list[Fault]:
        if self._stop_reason is not None:
            raise RunFault(self._stop_reason)
        faults, self._pending_faults = self._pending_faults, []
        if self.launcher is None:
            return faults
        for child in self.launcher.newly_exited():
            detail = child.exit_reason()
            if child.instance is not None:
                faults.append(Fault("vehicle_exited", self._now, child.instance + 1, detail))
            else:
                faults.append(Fault("world_exited", self._now, None, detail))
        return faults

    # ---- the GCS's view --------------------------------------------------------------------
    def hunters(self) -> list[HunterState]:
        """Each hunter's latest position moved to the hunt clock (:func:`at_clock`): the
        vehicles' telemetry arrives at different instants, up to a stream period (20 ms) plus
        the spread of their clocks apart, which at 4 m/s put the hunters several cm off
        each other's time in every frame."""
        states = self.fleet.states
        out = []
        for sysid in self.sysids:
            s = states[sysid]
            if s.position is not None and s.velocity is not None and s.connected:
                pos, vel = np.array(s.position), np.array(s.velocity)
                if s.position_time_s is not None and self._linked.get(sysid):
                    sampled = s.position_time_s - self._offsets[sysid]
                    pos = at_clock(pos, vel, sampled, self._now)
                self._last[sysid] = HunterState(sysid, pos, vel, in_air=s.in_air)
            if sysid not in self._last:
                raise VehicleFault(sysid, "no position yet")
            out.append(self._last[sysid])
        return out

    def linked(self) -> dict[int, bool]:
        return {s: connected for s, (connected, _, _) in self.fleet.clocks.items()}

    def vehicle_status(self) -> dict[int, VehicleStatus]:
        out = {}
        for sysid, st in self.fleet.states.items():
            out[sysid] = VehicleStatus(
                sysid=sysid,
                linked=st.connected,
                heartbeat_age_s=st.heartbeat_age_s,
                mode=st.mode,
                armed=st.armed,
                landed_state=_LANDED.get(st.landed_state, "undefined"),  # type: ignore[arg-type]
                position=None if st.position is None else np.array(st.position),
                velocity=None if st.velocity is None else np.array(st.velocity),
                battery_remaining=None if st.battery is None else st.battery.remaining,
            )
        return out

    def target(self) -> TargetState | None:
        view = self.picture_feed.snapshot().target(self.target_id)
        if view is None or view.stale:
            return None
        return TargetState(np.array(view.estimate()), np.array(view.velocity))

    def obstacles(self) -> tuple[Obstacle, ...]:
        return tuple(o.estimate() for o in self.picture_feed.snapshot().obstacles)

    def picture(self) -> PictureStatus:
        snap = self.picture_feed.snapshot()
        view = snap.target()
        reason = snap.stale_reason
        age = None if view is None else view.age_s
        return PictureStatus(age_s=age, stale=reason is not None, reason=reason or "")

    def take_events(self) -> list[BackendEvent]:
        out = []
        while (event := self._events.get_nowait()) is not None:
            text = _event_text(event)
            if text is not None:
                kind, line = text
                out.append(BackendEvent(self._now, event.sysid, kind, line))  # type: ignore[arg-type]
        return out

    def truth(self) -> dict[int, VehicleTruth]:
        return self.truth_feed.snapshot() if self.truth_feed is not None else {}

    # ---- commands --------------------------------------------------------------------------
    def command(self, commands: Mapping[int, Command]) -> None:
        for sysid, cmd in commands.items():
            v = self.fleet[sysid]
            if isinstance(cmd, PositionCommand):
                v.set_position_target(
                    _vec3(cmd.position), _vec3(cmd.velocity), _vec3(cmd.acceleration), cmd.yaw
                )
            elif isinstance(cmd, AttitudeCommand):
                q = cmd.q_ned
                v.set_attitude_target((float(q[0]), float(q[1]), float(q[2]), float(q[3])),
                                      cmd.thrust)

    async def _ensure(
        self,
        v: VehicleHandle,
        what: str,
        send: Callable[[], Awaitable[object]],
        done: Callable[[VehicleState], bool],
    ) -> None:
        """Send a command until the vehicle's state shows it done (a lossy link loses
        commands and acks alike), with backoff, within ``COMMAND_BUDGET_S[what]``
        simulation seconds. A final refusal (DENIED, UNSUPPORTED, ...) ends it at once.

        A vehicle whose link is lost is waited for (a lossy radio drops heartbeats too) up
        to ``GONE_AFTER_S``; then it is gone (:class:`VehicleGone`): the phase goes on
        without it, as the hunt does.
        """
        budget = COMMAND_BUDGET_S[what]
        loop = asyncio.get_running_loop()
        give_up = loop.time() + budget / self.k
        wait, last = ENSURE_FIRST_WAIT_S, "no answer"
        while not done(v.state):
            if not v.state.connected:
                try:
                    await v.wait_for(lambda s: s.connected, GONE_AFTER_S, "linked again")
                except WaitTimeout:
                    raise VehicleGone(v.sysid, f"link lost during {what}") from None
                give_up = max(give_up, loop.time() + wait / self.k)
            try:
                await send()
            except CommandError as e:
                if e.result is not None and e.result not in RETRYABLE:
                    raise VehicleFault(v.sysid, f"{what}: {e}") from None
                last = str(e)
            except WaitTimeout as e:  # a command that waits on the vehicle's state itself
                last = str(e)
            try:
                await v.wait_for(done, wait, what)
                return
            except WaitTimeout:
                pass
            if loop.time() >= give_up:
                raise VehicleFault(
                    v.sysid, f"{what} not seen within {budget:g} s (last: {last})"
                )
            wait = min(wait * 2.0, ENSURE_MAX_WAIT_S)

    async def takeoff_all(self, altitude: float, timeout: float = 60.0) -> None:
        async def one(v: VehicleHandle) -> None:
            await self._ensure(v, "arm", v.arm, lambda s: s.armed)
            await self._ensure(
                v,
                "takeoff",
                lambda: v.takeoff(altitude),
                lambda s: s.mode == FlightMode.TAKEOFF or s.in_air,
            )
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

        await _each(self.fleet, one, "takeoff")

    async def start_offboard_all(self) -> None:
        async def one(v: VehicleHandle) -> None:
            if v.state.connected:
                await self._ensure(
                    v, "offboard", v.start_offboard, lambda s: s.mode == FlightMode.OFFBOARD
                )

        await _each(self.fleet, one, "offboard")

    async def land_all(self, sysids: Sequence[int] | None = None, timeout: float = 60.0) -> None:
        chosen = set(self.sysids if sysids is None else sysids)

        async def one(v: VehicleHandle) -> None:
            if v.sysid not in chosen:
                return
            v.stop_setpoints()
            if v.state.armed and v.state.connected:
                await self._ensure(
                    v, "land", v.land, lambda s: s.mode == FlightMode.LAND or not s.armed
                )
                await v.wait_armed(False, timeout=timeout)

        await _each(self.fleet, one, "landing")

    async def vehicle_command(
        self, sysid: int, command: VehicleCommand, altitude: float | None = None
    ) -> CommandOutcome:
        v = self.fleet[sysid]
        if command in ("hold", "land", "rtl", "kill"):
            v.stop_setpoints()
        seen = len(v.state.status_texts)
        try:
            if command == "arm":
                await v.arm()
            elif command == "disarm":
                await v.disarm()
            elif command == "kill":
                await v.disarm(force=True)
            elif command == "takeoff":
                await v.takeoff(altitude if altitude is not None else 2.5)
            elif command == "hold":
                await v.hold()
            elif command == "land":
                await v.land()
            elif command == "rtl":
                await v.rtl()
            else:
                raise ValueError(f"unknown vehicle command {command!r}")
        except CommandError as e:
            result = e.result.name if e.result is not None else "NO_ACK"
            return CommandOutcome(sysid, command, False, result, _refusal(v, seen))
        except FleetError as e:
            return CommandOutcome(sysid, command, False, "NOT_READY", str(e))
        return CommandOutcome(sysid, command, True, "ACCEPTED")

    async def get_param(self, sysid: int, name: str) -> float:
        return (await self.fleet[sysid].get_param(name)).value

    async def set_param(self, sysid: int, name: str, value: float) -> float:
        return (await self.fleet[sysid].set_param(name, value)).value

    def move_target(self, position: Sequence[float]) -> None:
        """Ask the simulated world (over zenoh) to move its static target to ``position``.

        The world process subscribes to ``keys.world_control_key(arena, "move_target")``;
        the picture shows the target where it went. Unsupported when this run did not
        launch the world.
        """
        world = self._world_control
        if world is None:
            raise BackendUnsupported("this run does not own the simulated world")
        try:
            move = MoveTarget(tuple(position))  # type: ignore[arg-type]
        except PayloadError as e:
            raise ValueError(str(e)) from None
        session, arena = world
        self.picture_feed.state.forget_target(self.target_id or "0")  # the jump is ours
        session.put(keys.world_control_key(arena, keys.WORLD_CONTROL_MOVE_TARGET),
                    encode_move_target(move))

    async def close(self) -> None:
        try:
            if self.state_publisher is not None:
                self.state_publisher.close()  # watchers see the ground station gone
            self._events.close()
            self.picture_feed.close()
            if self.truth_feed is not None:
                self.truth_feed.close()
            await self.fleet.close()
        finally:
            if self.launcher is not None:
                self.launcher.stop()


def _vec3(a: np.ndarray) -> tuple[float, float, float]:
    return (float(a[0]), float(a[1]), float(a[2]))


def _refusal(v: VehicleHandle, seen: int) -> str:
    """The newest STATUSTEXT the vehicle sent since the command went out."""
    texts = v.state.status_texts[seen:]
    return texts[-1].text if texts else ""


def _event_text(event: FleetEvent) -> tuple[str, str] | None:
    if isinstance(event, StatusText):
        return "statustext", f"[{event.severity_name}] {event.text}"
    if isinstance(event, LinkLost):
        return "link_lost", f"link lost ({event.silent_s:.1f} s silent)"
    if isinstance(event, LinkBack):
        return "link_back", f"link back after {event.outage_s:.1f} s"
    if isinstance(event, ModeChanged):
        new = event.new.label if event.new is not None else "unknown"
        return "mode", f"mode {new}"
    if isinstance(event, ArmedChanged):
        return "armed", "armed" if event.armed else "disarmed"
    if isinstance(event, LandedStateChanged):
        name = _LANDED.get(LandedState(event.new), str(event.new))
        return "landed", f"landed state {name}"
    return None


async def _each(
    fleet: Fleet, action: Callable[[VehicleHandle], Awaitable[None]], what: str
) -> None:
    """Run ``action`` on every vehicle at once and let every one finish; the failures as
    one VehicleFault (naming the first vehicle, listing all)."""
    results = await asyncio.gather(*(action(v) for v in fleet), return_exceptions=True)
    failed: list[tuple[int, BaseException]] = []
    for v, r in zip(fleet, results, strict=True):
        if isinstance(r, VehicleGone):
            log.warning("%s: %s goes on without it", r, what)
        elif isinstance(r, VehicleFault):
            failed.append((v.sysid, r))
        elif isinstance(r, FleetError | TimeoutError):
            failed.append((v.sysid, VehicleFault(v.sysid, f"{what}: {r}")))
        elif isinstance(r, BaseException):
            raise r
    if failed:
        text = "; ".join(str(e) for _, e in failed)
        raise VehicleFault(failed[0][0], text.removeprefix(f"vehicle {failed[0][0]}: "))


async def _wait_connected(fleet: Fleet, launcher: Launcher | None) -> None:
    """Until every vehicle is ready, failing fast if a child dies (busy port, bad option)."""
    waiter = asyncio.ensure_future(fleet.wait_connected(timeout=CONNECT_TIMEOUT_S))
    try:
        while not waiter.done():
            if launcher is not None:
                launcher.check()
            await asyncio.wait({waiter}, timeout=0.05)
        try:
            waiter.result()
        except FleetError as e:
            raise UserError(f"vehicles not connected: {e}") from None
    finally:
        waiter.cancel()


__all__ = ["GCS_MESSAGE_RATES", "MavlinkBackend", "TruthFeed"]
