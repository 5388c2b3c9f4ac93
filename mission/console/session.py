"""The operator's session: one backend, the hunt missions the operator starts, and the
actions of the command line carried out on them (no textual in here, no algorithm either).

Everything flies through the backend contract and :class:`mission.hunt.HuntMission`, as
``uav-hunt run`` does. The session and its mission loop run on the ground station's own
asyncio loop, in a thread of their own (:class:`GcsThread`), never on the console's: a
repaint of the terminal cannot delay a setpoint. The console reads the views the GCS thread
publishes (immutable snapshots) and sends commands in with :meth:`GcsThread.call`.
In-process, the backend is paced against the wall clock and an idle clock lets simulation
time pass while no mission flies, so that commands take effect as they would on real
vehicles.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import threading
from collections import deque
from collections.abc import Callable, Coroutine, Mapping
from concurrent.futures import Future
from typing import Any, TypeVar

from gcs.hunt.controller import Command, ControlMode
from mission.backends.contract import Backend, BackendUnsupported, CommandOutcome
from mission.console.commands import (
    Action,
    ControlAction,
    DetailAction,
    MissionAction,
    ParamAction,
    StrategyAction,
    TargetAction,
    VehicleAction,
    help_lines,
    resolve,
)
from mission.console.mirror import mirror_view
from mission.console.state import ConsoleView, Tracker, build_view
from mission.errors import MissionError
from mission.hunt import OFFBOARD_WARMUP_S, HuntMission
from mission.run import RunOptions, open_backend, truth_summary, write_outputs
from mission.scenario import Scenario
from mission.strategies import AVAILABLE as STRATEGIES

log = logging.getLogger(__name__)

IDLE_TICK_S = 0.05  # simulation s per idle-clock step (in-process)
IDLE_MAX_SPEED = 10.0  # fastest idle time passes (x wall) in-process (CPU-bound near that)
LAND_TIMEOUT_S = 60.0
TAKES_OVER = ("hold", "land", "rtl", "kill", "disarm")  # the operator takes the vehicle back

PUBLISH_PERIOD_S = 0.1  # wall s between the views the GCS thread publishes
SHUTDOWN_TIMEOUT_S = LAND_TIMEOUT_S + 30.0  # wall s a stop waits for the backend to close

Say = Callable[[str, str], None]  # (text, style)
T = TypeVar("T")


class OperatorBackend:
    """The backend as the hunt sees it, minus the vehicles the operator took over.

    Delegates everything; :meth:`command` drops setpoints for sysids in ``released``, so a
    running hunt cannot fight an operator's ``hold`` or ``land`` on one vehicle.
    """

    def __init__(self, inner: Backend) -> None:
        self.inner = inner
        self.released: set[int] = set()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def command(self, commands: Mapping[int, Command]) -> None:
        self.inner.command({s: c for s, c in commands.items() if s not in self.released})


class ConsoleSession:
    """What the console does, in operator verbs; ``say`` gets every line for the event log."""

    def __init__(self, scenario: Scenario, options: RunOptions, say: Say) -> None:
        self.scenario = scenario
        self.options = options
        self.say = say
        self.strategy_name = scenario.strategy.name
        self.control: ControlMode = options.control or scenario.control.mode
        self.backend: OperatorBackend | None = None
        self.mission: HuntMission | None = None
        self.flown: list[HuntMission] = []
        self.task: asyncio.Task | None = None
        self.hunt_end: float | None = None
        self.phase = "idle"
        self.landing = False
        self.tracker = Tracker(scenario.sysids)
        self._clock: asyncio.Task | None = None
        self.closed = False
        self.idle_speed: float | None = None

    @property
    def sysids(self) -> tuple[int, ...]:
        return tuple(self.scenario.sysids)

    @property
    def strategies(self) -> tuple[str, ...]:
        return STRATEGIES

    # ---- life cycle -----------------------------------------------------------------------
    async def open(
        self,
        backend: Backend | None = None,
        pace: float | None = None,
        idle_speed: float | None = None,
        idle_clock: bool = True,
    ) -> None:
        """Open the scenario's backend (or take ``backend``); in-process, pace it at ``pace``
        (default the scenario's speed factor) and run the idle clock at ``idle_speed`` x wall
        time (default the pace, at most IDLE_MAX_SPEED); without ``idle_clock`` simulation
        time passes only while a mission flies (deterministic snapshots)."""
        self.idle_speed = idle_speed
        inner = backend if backend is not None else await open_backend(self.scenario, self.options)
        self.backend = OperatorBackend(inner)
        if self.options.mode == "inprocess" and hasattr(inner, "pace"):
            inner.pace = pace if pace is not None else self.scenario.speed_factor
            if idle_clock:
                self._clock = asyncio.create_task(
                    self._idle_clock(), name="console-idle-clock"
                )

    async def _idle_clock(self) -> None:
        """Simulation time passes while no mission flies (in-process), at the pace, or at
        most IDLE_MAX_SPEED x wall time when the backend is unpaced (tests)."""
        assert self.backend is not None
        loop = asyncio.get_running_loop()
        pace = getattr(self.backend.inner, "pace", None) or IDLE_MAX_SPEED
        speed = self.idle_speed or min(pace, IDLE_MAX_SPEED)
        while True:
            if self.busy:
                await asyncio.sleep(0.02)
                continue
            w0 = loop.time()
            await self.backend.advance(IDLE_TICK_S)
            await asyncio.sleep(max(IDLE_TICK_S / speed - (loop.time() - w0), 0.0))

    def check_alive(self) -> None:
        """Raise what killed the idle clock, if it died (a fault of the GCS, not a refusal)."""
        c = self._clock
        if c is not None and c.done() and not c.cancelled() and c.exception() is not None:
            raise RuntimeError(f"the idle clock stopped: {c.exception()!r}") from c.exception()

    @property
    def busy(self) -> bool:
        """A mission task drives the clock now."""
        return self.task is not None and not self.task.done()

    def any_in_air(self) -> bool:
        if self.backend is None:
            return False
        return any(st.in_air or st.armed for st in self.backend.vehicle_status().values())

    async def shutdown(self, land: bool) -> dict | None:
        """Stop the mission, land the airborne vehicles if asked, close the backend and write
        the run folder if a hunt was flown; the report (or None)."""
        if self.closed:
            return None
        await self._stop_mission()
        report = None
        backend = self.backend
        try:
            if backend is not None and land and self.any_in_air():
                self.say("landing every vehicle before quitting", "yellow")
                armed = [s for s, st in backend.vehicle_status().items() if st.armed]
                try:
                    await asyncio.wait_for(backend.land_all(armed), LAND_TIMEOUT_S)
                except (MissionError, TimeoutError) as e:
                    self.say(f"land all: {e}", "red")
            truth = truth_summary(backend) if backend is not None else {}
        finally:
            if self._clock is not None:
                self._clock.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await self._clock
            if backend is not None:
                await backend.close()
            self.closed = True
        flown = [m for m in self.flown if m.hunt_start is not None]
        if flown:
            m = flown[-1]
            report = write_outputs(m.scenario, m.result(), truth, self.options, m.control)
            self.say(f"report, trajectories and plots in {self.options.out_dir}/", "green")
        return report

    # ---- what the console shows ---------------------------------------------------------------
    def view(self) -> ConsoleView:
        assert self.backend is not None
        self._update_phase()
        b = self.scenario.arena.bounds
        view = build_view(
            self.backend,
            self.tracker,
            phase=self.phase,
            strategy_name=self.strategy_name,
            control=self.control,
            mission=self.mission,
            hunt_end=self.hunt_end,
            flying=self.busy,
            bounds=(tuple(b.lower), tuple(b.upper)),
            capture_radius=self.scenario.capture.radius,
        )
        # `console --attach` watchers: the view on zenoh (at most 5 Hz; nothing in-process).
        # The one publication call site of the session: whichever thread builds the view
        # calls it (StatePublisher is thread-safe), so it moves with view() as it is.
        mirror_view(self.backend, view, self.scenario.name, self.scenario.arena.name)
        return view

    def events(self) -> list[tuple[str, str]]:
        """Vehicle events since the last call, as log lines (text, style)."""
        assert self.backend is not None
        out = []
        for e in self.backend.take_events():
            style = ""
            if e.kind == "link_lost" or "CRITICAL" in e.text or "EMERGENCY" in e.text:
                style = "red"
            elif e.kind == "link_back" or "WARNING" in e.text:
                style = "yellow"
            out.append((f"{e.t:7.2f}  v{e.sysid}  {e.text}", style))
        return out

    def _set_phase(self, phase: str) -> None:
        if phase != self.phase:
            t = self.backend.now() if self.backend is not None else 0.0
            self.say(f"{t:7.2f}  phase {self.phase} -> {phase}", "bold cyan")
            self.phase = phase

    def _update_phase(self) -> None:
        assert self.backend is not None
        if self.landing:
            status = self.backend.vehicle_status().values()
            if not any(st.armed for st in status):
                self.landing = False
                self._set_phase("landed")
            else:
                self._set_phase("landing")

    # ---- the operator's actions ---------------------------------------------------------------
    async def run(self, action: Action, selected: int | None) -> None:
        """Carry out one parsed action; every result goes to ``say``. Never raises for a
        refusal (a refused command is a line in the log)."""
        if isinstance(action, VehicleAction):
            await self._vehicles(action, selected)
        elif isinstance(action, MissionAction):
            if action.command == "start":
                self._start()
            elif action.command == "hunt":
                self._hunt()
            elif action.command == "help":
                for line in help_lines():
                    self.say(line, "")
        elif isinstance(action, StrategyAction):
            self.strategy_name = action.name
            later = " (the running hunt keeps its own)" if self.busy else ""
            self.say(f"strategy {action.name} for the next hunt{later}", "green")
        elif isinstance(action, ControlAction):
            self.control = action.mode
            later = " (the running hunt keeps its own)" if self.busy else ""
            self.say(f"control {action.mode} for the next hunt{later}", "green")
        elif isinstance(action, TargetAction):
            self._move_target(action.position)
        elif isinstance(action, ParamAction):
            await self.param(action, selected)
        elif isinstance(action, DetailAction):
            pass  # the app opens the view

    def _refuse(self, text: str) -> None:
        self.say(text, "red")

    async def _vehicles(self, action: VehicleAction, selected: int | None) -> None:
        assert self.backend is not None
        sysids = resolve(action.targets, selected, self.sysids)
        if not sysids:
            self._refuse(f"{action.command}: no vehicle selected (give ids or `all`)")
            return
        if action.command in TAKES_OVER and self.busy:
            self.backend.released.update(sysids)
            if set(self.sysids) <= self.backend.released:
                await self._stop_mission()
                self.say(f"{action.command}: the hunt stops; the operator has every vehicle",
                         "yellow")
        if action.command == "land" and set(sysids) == set(self.sysids):
            self.landing = True
        outcomes = await asyncio.gather(
            *(self.backend.vehicle_command(s, action.command, action.altitude)
              for s in sysids),
            return_exceptions=True,
        )
        for s, o in zip(sysids, outcomes, strict=True):
            if isinstance(o, CommandOutcome):
                self.say(f"{self.backend.now():7.2f}  {o}", "green" if o.accepted else "red")
            elif isinstance(o, BaseException):
                self._refuse(f"vehicle {s}: {action.command} failed: {o}")

    def _new_mission(self) -> HuntMission:
        assert self.backend is not None
        scenario = self.scenario.with_overrides(strategy=self.strategy_name)
        self.backend.released.clear()
        self.mission = HuntMission(
            scenario,
            self.backend,
            control=self.control,
            # every control tick: phase changes are logged at the simulation time they happen
            on_progress=lambda p: self._set_phase(p.phase),
        )
        self.flown.append(self.mission)
        self.hunt_end = None
        self.landing = False
        return self.mission

    def _start(self) -> None:
        assert self.backend is not None
        if self.busy:
            self._refuse("start: a mission is flying (hold or land first)")
            return
        flying = [s for s, st in self.backend.vehicle_status().items() if st.in_air]
        if flying:
            self._refuse(f"start: vehicles {', '.join(map(str, flying))} are in the air "
                         "(use `hunt`, or land first)")
            return
        m = self._new_mission()
        self.say(f"start: take off, fly to the starts, hunt ({self.strategy_name}, "
                 f"{self.control})", "green")

        async def fly() -> None:
            self._set_phase("takeoff")
            await m.takeoff()
            await m.fly_to_starts()
            await self._hunt_and_hold(m)

        self.task = asyncio.create_task(self._guard(fly(), "start"), name="console-mission")

    def _hunt(self) -> None:
        assert self.backend is not None
        if self.busy:
            self._refuse("hunt: a mission is flying (hold or land first)")
            return
        grounded = [s for s, st in self.backend.vehicle_status().items() if not st.in_air]
        if grounded:
            self._refuse(f"hunt: vehicles {', '.join(map(str, grounded))} are not in the air "
                         "(use `start`)")
            return
        m = self._new_mission()
        self.say(f"hunt: from where they are ({self.strategy_name}, {self.control})", "green")

        async def offboard_soon() -> None:
            t0 = self.backend.now()  # type: ignore[union-attr]
            while self.backend.now() - t0 < OFFBOARD_WARMUP_S:  # type: ignore[union-attr]
                await asyncio.sleep(0.02)
            await self.backend.start_offboard_all()  # type: ignore[union-attr]

        async def fly() -> None:
            switch = asyncio.create_task(offboard_soon())
            try:
                await self._hunt_and_hold(m)
            finally:
                switch.cancel()

        self.task = asyncio.create_task(self._guard(fly(), "hunt"), name="console-mission")

    async def _hunt_and_hold(self, m: HuntMission) -> None:
        assert self.backend is not None
        captured = await m.hunt()
        self.hunt_end = self.backend.now()
        if captured:
            self.say(f"{self.hunt_end:7.2f}  captured in {m.result().capture_time_s:.2f} s",
                     "bold green")
        else:
            self.say(f"{self.hunt_end:7.2f}  not captured within "
                     f"{m.scenario.time_limit_s:.0f} s", "yellow")
        self.phase = m.phase
        await self._hold_all("the hunt is over")

    async def _hold_all(self, why: str) -> None:
        assert self.backend is not None
        airborne = [s for s, st in self.backend.vehicle_status().items() if st.in_air]
        if not airborne:
            return
        self.say(f"{why}: every airborne vehicle holds (`land all` to land)", "")
        outcomes = await asyncio.gather(
            *(self.backend.vehicle_command(s, "hold") for s in airborne)
        )
        for o in outcomes:
            self.say(f"{self.backend.now():7.2f}  {o}", "green" if o.accepted else "red")

    async def _guard(self, flight, what: str) -> None:
        try:
            await flight
        except asyncio.CancelledError:
            raise
        except MissionError as e:
            self._refuse(f"{what}: {e}")
            with contextlib.suppress(Exception):
                await self._hold_all(f"{what} failed")
        except Exception as e:  # a fault degrades the mission, never the console
            log.exception("%s failed", what)
            self._refuse(f"{what}: {type(e).__name__}: {e}")

    async def _stop_mission(self) -> None:
        if self.task is None or self.task.done():
            return
        self.task.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await self.task
        m = self.mission
        if m is not None and m.hunt_start is not None and self.backend is not None:
            self.hunt_end = self.backend.now()
            if m.recording.hunt_end_t is None or m.phase in ("hunt", "captured"):
                m.recording.mark_hunt_end(self.hunt_end)

    def _move_target(self, position: tuple[float, float, float]) -> None:
        assert self.backend is not None
        try:
            self.backend.move_target(position)
        except (BackendUnsupported, ValueError) as e:
            self._refuse(f"target: refused: {e}")
            return
        p = ", ".join(f"{c:g}" for c in position)
        self.say(f"{self.backend.now():7.2f}  target moved to ({p})", "green")

    async def param(self, action: ParamAction, selected: int | None) -> float | None:
        """Read (or set and read back) a parameter; the value, logged, or None if refused."""
        assert self.backend is not None
        sysid = action.sysid if action.sysid is not None else selected
        if sysid is None:
            self._refuse("param: no vehicle selected (give an id)")
            return None
        try:
            if action.value is None:
                value = await self.backend.get_param(sysid, action.name)
                self.say(f"vehicle {sysid}: {action.name} = {value:g}", "green")
            else:
                value = await self.backend.set_param(sysid, action.name, action.value)
                ok = math.isclose(value, action.value, rel_tol=1e-6, abs_tol=1e-9)
                self.say(f"vehicle {sysid}: {action.name} set {action.value:g}, read back "
                         f"{value:g}", "green" if ok else "yellow")
        except KeyError:
            self._refuse(f"vehicle {sysid}: param {action.name}: no such parameter")
            return None
        except Exception as e:  # a link or a vehicle said no: one line, never a traceback
            self._refuse(f"vehicle {sysid}: param {action.name}: {e or type(e).__name__}")
            return None
        return value


class GcsDown(RuntimeError):
    """The GCS thread is not running (stopped, or crashed): a command cannot be carried out."""


class GcsThread:
    """A :class:`ConsoleSession` on its own asyncio loop in a dedicated thread.

    The one interface between the console (textual's loop, another thread) and the ground
    station, all of it thread-safe:

    - :attr:`view` / :attr:`seq`: the latest :class:`ConsoleView`, an immutable snapshot
      published every ``period`` wall s (the UI reads it, it never calls the backend);
    - :meth:`take_lines`: the event-log lines the session said since the last call;
    - :meth:`call`: a coroutine of the session run on the GCS loop, awaited from the UI's
      loop (``run_coroutine_threadsafe`` + ``wrap_future``); raises :class:`GcsDown`
      instead of hanging when the thread has stopped;
    - :attr:`error` and ``on_stop``: what made the thread stop, told once, from the GCS
      thread (the callback must not block: the console posts it to its own loop).

    The thread lives until the backend is closed: the launcher's child processes are tied to
    the thread that started them (PR_SET_PDEATHSIG), and :meth:`stop` closes the backend
    (without landing) if the console did not, so no process outlives the console.
    """

    def __init__(self, session: ConsoleSession, period: float = PUBLISH_PERIOD_S) -> None:
        self.session = session
        self.period = period
        self.view: ConsoleView | None = None
        self.seq = 0  # published views so far
        self.error: BaseException | None = None
        self.on_stop: Callable[[BaseException | None], None] | None = None
        self.loop = asyncio.new_event_loop()
        self._lines: deque[tuple[str, str]] = deque()
        self._pending: set[Future] = set()
        self._lock = threading.Lock()
        self._stop: asyncio.Event | None = None
        self._started = threading.Event()
        self._done = threading.Event()
        self.thread = threading.Thread(target=self._main, name="console-gcs", daemon=True)
        session.say = self.say

    # ---- the UI's side ----------------------------------------------------------------------
    def start(self) -> None:
        self.thread.start()
        self._started.wait()

    @property
    def running(self) -> bool:
        return self._started.is_set() and not self._done.is_set()

    def say(self, text: str, style: str = "") -> None:
        """A line for the event log (any thread)."""
        self._lines.append((text, style))

    def take_lines(self) -> list[tuple[str, str]]:
        out = []
        while self._lines:
            out.append(self._lines.popleft())
        return out

    def submit(self, coro: Coroutine[Any, Any, T]) -> Future[T]:
        """Run ``coro`` on the GCS loop; its concurrent future (failed with GcsDown if the
        thread stops first)."""
        with self._lock:
            if not self.running:
                coro.close()
                raise GcsDown(self._why())
            fut = asyncio.run_coroutine_threadsafe(coro, self.loop)
            self._pending.add(fut)
        fut.add_done_callback(self._pending.discard)
        return fut

    async def call(self, coro: Coroutine[Any, Any, T]) -> T:
        """``coro`` run on the GCS loop, awaited on the caller's loop."""
        return await asyncio.wrap_future(self.submit(coro))

    def stop(self, timeout: float = SHUTDOWN_TIMEOUT_S) -> None:
        """Close the backend if it is open (no landing), stop the loop and join the thread
        (any thread but the GCS's; idempotent)."""
        if not self._started.is_set():
            return
        if not self._done.is_set() and self._stop is not None:
            with contextlib.suppress(RuntimeError):  # the loop has just closed
                self.loop.call_soon_threadsafe(self._stop.set)
        self.thread.join(timeout)

    def _why(self) -> str:
        if self.error is not None:
            return f"the ground station stopped: {type(self.error).__name__}: {self.error}"
        return "the ground station is not running"

    # ---- the GCS thread -----------------------------------------------------------------------
    def _main(self) -> None:
        asyncio.set_event_loop(self.loop)
        try:
            self.loop.run_until_complete(self._serve())
        except BaseException as e:  # a crash of the GCS: told to the console, never hidden
            log.exception("the console's GCS thread crashed")
            self.error = e
        finally:
            self._started.set()
            with self._lock:
                self._done.set()
                pending, self._pending = self._pending, set()
            for fut in pending:
                if not fut.done():
                    with contextlib.suppress(Exception):
                        fut.set_exception(GcsDown(self._why()))
            self._close_loop()
            if self.on_stop is not None:
                with contextlib.suppress(Exception):
                    self.on_stop(self.error)

    def _close_loop(self) -> None:
        loop = self.loop
        with contextlib.suppress(Exception):
            tasks = asyncio.all_tasks(loop)
            for t in tasks:
                t.cancel()
            if tasks:
                loop.run_until_complete(asyncio.gather(*tasks, return_exceptions=True))
            loop.run_until_complete(loop.shutdown_asyncgens())
        loop.close()

    async def _serve(self) -> None:
        self._stop = asyncio.Event()
        self._started.set()
        publisher = asyncio.create_task(self._publish(), name="console-publish")
        stop = asyncio.create_task(self._stop.wait())
        try:
            await asyncio.wait({publisher, stop}, return_when=asyncio.FIRST_COMPLETED)
            if publisher.done():
                publisher.result()  # raises what stopped it
        except BaseException as e:
            self.error = e
            self.say(f"the ground station crashed: {type(e).__name__}: {e}", "bold red")
        finally:
            publisher.cancel()
            stop.cancel()
            if not self.session.closed and self.session.backend is not None:
                try:  # the processes go with the console, airborne vehicles are left holding
                    await asyncio.wait_for(self.session.shutdown(land=False),
                                           SHUTDOWN_TIMEOUT_S)
                except BaseException as e:
                    log.exception("closing the backend failed")
                    self.say(f"closing the backend: {type(e).__name__}: {e}", "red")
        if self.error is not None:
            raise self.error

    async def _publish(self) -> None:
        """Every ``period``: the vehicles' events to the log and a fresh view."""
        s = self.session
        while True:
            if s.backend is not None and not s.closed:
                s.check_alive()
                for text, style in s.events():
                    self.say(text, style)
                self.view = s.view()
                self.seq += 1
            await asyncio.sleep(self.period)
