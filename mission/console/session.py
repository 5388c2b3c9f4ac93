"""The operator's session: one backend, the hunt missions the operator starts, and the
actions of the command line carried out on them (no textual in here, no algorithm either).

Everything flies through the backend contract and :class:`mission.hunt.HuntMission`, as
``uav-hunt run`` does. The session and its mission loop run on the ground station's own
asyncio loop, never on the console's, so a repaint of the terminal cannot delay a setpoint:
in a process of its own for vehicles over MAVLink (:class:`GcsProcess`: a thread would share
the GIL with textual's), in a thread for in-process runs (:class:`GcsThread`). Either way the
console reads the views the GCS publishes (immutable snapshots, :attr:`GcsThread.view`) and
sends the operator's commands in by name (:meth:`GcsThread.call`), see :func:`open_gcs`.
In-process, the backend is paced against the wall clock and an idle clock lets simulation
time pass while no mission flies, so that commands take effect as they would on real
vehicles.
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import inspect
import logging
import math
import os
import pickle
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
from collections import deque
from collections.abc import Callable, Coroutine, Mapping
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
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
from mission.console.mirror import mirror_line, mirror_view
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


@dataclass(frozen=True)
class SessionStatus:
    """The session as the console needs to know it, published with every view."""

    opened: bool  # the backend is open
    closed: bool  # ... and closed again (the console is done)
    phase: str
    busy: bool  # a mission flies
    pids: tuple[int, ...] = ()  # the processes the backend started (SITL)


SESSION_CALLS = frozenset({"open", "run", "param", "shutdown", "any_in_air"})
Call = str | Callable[..., Any]  # a ConsoleSession method's name, or fn(session, *args)


async def invoke(session: ConsoleSession, fn: Call, args: tuple, kwargs: dict) -> Any:
    """Carry out one call of the console on the GCS's loop: ``session.<fn>(*args)`` for a
    name in SESSION_CALLS, else ``fn(session, *args)`` (the benchmark's probes)."""
    if isinstance(fn, str):
        if fn not in SESSION_CALLS:
            raise ValueError(f"not a session call: {fn!r}")
        result = getattr(session, fn)(*args, **kwargs)
    else:
        result = fn(session, *args, **kwargs)
    if inspect.isawaitable(result):
        result = await result
    return result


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
    """What the console does, in operator verbs; ``emit`` gets every line for the event log."""

    def __init__(self, scenario: Scenario, options: RunOptions, emit: Say) -> None:
        self.scenario = scenario
        self.options = options
        self.emit = emit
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

    def status(self) -> SessionStatus:
        launcher = getattr(self.backend.inner if self.backend else None, "launcher", None)
        pids = tuple(c.proc.pid for c in getattr(launcher, "children", ()))
        return SessionStatus(opened=self.backend is not None, closed=self.closed,
                             phase=self.phase, busy=self.busy, pids=pids)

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

    def say(self, text: str, style: str = "") -> None:
        """A line of the session's for the event log. The vehicles' events that came in
        before it go first: they are otherwise passed on every publishing period, and a
        phase change said in between showed above a STATUSTEXT sent seconds before it."""
        self.pass_events()
        self.emit(text, style)

    def pass_events(self) -> None:
        """The vehicles' events since the last look, to the event log (text, style)."""
        if self.backend is None:
            return
        for e in self.backend.take_events():
            style = ""
            if e.kind == "link_lost" or "CRITICAL" in e.text or "EMERGENCY" in e.text:
                style = "red"
            elif e.kind == "link_back" or "WARNING" in e.text:
                style = "yellow"
            self.emit(f"{e.t:7.2f}  v{e.sysid}  {e.text}", style)

    def _set_phase(self, phase: str) -> None:
        if phase != self.phase:
            t = self.backend.now() if self.backend is not None else 0.0
            self.say(f"{t:7.2f}  phase {self.phase} -> {phase}", "bold cyan")
            self.phase = phase

    def _update_phase(self) -> None:
        assert self.backend is not None
        if self.landing:
            # a lost vehicle cannot be landed from here: its row says LOST, and the landing
            # is over when every vehicle the GCS still hears has disarmed
            status = self.backend.vehicle_status().values()
            if not any(st.armed for st in status if st.linked):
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
        self.publishing = True  # False: no views (the benchmark's console-less windows)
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
        session.emit = self.say

    # ---- the UI's side ----------------------------------------------------------------------
    def start(self) -> None:
        self.thread.start()
        self._started.wait()

    @property
    def running(self) -> bool:
        return self._started.is_set() and not self._done.is_set()

    def say(self, text: str, style: str = "") -> None:
        """A line of the session's for the event log (any thread)."""
        self.mirror(text, style)
        self._lines.append((text, style))

    def mirror(self, text: str, style: str = "") -> None:
        """A line for `console --attach` watchers (any thread; StatePublisher is safe)."""
        mirror_line(self.session.backend, text, style)

    def take_lines(self) -> list[tuple[str, str]]:
        out = []
        while self._lines:
            out.append(self._lines.popleft())
        return out

    @property
    def status(self) -> SessionStatus:
        return self.session.status()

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

    async def call(self, fn: Call, *args: Any, **kwargs: Any) -> Any:
        """:func:`invoke` ``fn`` on the GCS loop, awaited on the caller's loop."""
        return await asyncio.wrap_future(self.submit(invoke(self.session, fn, args, kwargs)))

    async def aclose(self) -> None:
        """Close the backend (no landing) and end the thread, from the caller's loop."""
        await asyncio.to_thread(self.stop)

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
            if self.publishing and s.backend is not None and not s.closed:
                s.pass_events()
                self.view = s.view()
                self.seq += 1
            await asyncio.sleep(self.period)


# ---- the ground station in a process of its own -----------------------------------------------
# The console's default for vehicles over MAVLink: a GCS thread shares the GIL with
# textual's, and on a loaded machine every handover of the GIL waits for the other thread
# to be scheduled (bench_console: 20 vehicles, setpoint p99 6.6 x the console-less run).
# Messages are pickled tuples, length-prefixed, over a socketpair; both ends are asyncio
# streams, so neither side ever blocks on the other.
#   GCS -> console: ("view", seq, view, status) ("lines", [...]) ("status", status)
#                   ("reply", id, ok, value) ("bye", error text or None)
#   console -> GCS: ("init", scenario, options, period) ("call", id, fn, args, kwargs)
#                   ("ack", seq) ("publishing", bool) ("say", text, style) ("stop",)
# A view is sent only once the previous one was acknowledged: a slow console gets fewer
# views, never a backlog. EOF on the socket (the console is gone, however) is a stop.

_HEADER = struct.Struct("!I")


def _send(writer: asyncio.StreamWriter, msg: tuple) -> None:
    data = pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
    writer.write(_HEADER.pack(len(data)) + data)


async def _receive(reader: asyncio.StreamReader) -> tuple | None:
    try:
        (n,) = _HEADER.unpack(await reader.readexactly(_HEADER.size))
        return pickle.loads(await reader.readexactly(n))
    except (asyncio.IncompleteReadError, ConnectionError):
        return None


def _portable(e: BaseException) -> BaseException:
    """``e``, or a RuntimeError saying what it was when it cannot cross a pickle."""
    try:
        pickle.loads(pickle.dumps(e))
        return e
    except Exception:
        return RuntimeError(f"{type(e).__name__}: {e}")


def _process_entry() -> None:
    """The GCS process (``python -c``, the socket's fd in argv): a ConsoleSession serving
    the console. Its stdout and stderr are a log file of the console's (the terminal is
    textual's)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the console's to handle
    with contextlib.suppress(Exception):  # and the GCS goes when the console goes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    logging.basicConfig(level=logging.WARNING)
    sock = socket.socket(fileno=int(sys.argv[1]))
    sys.exit(asyncio.run(_process_serve(sock)))


async def _process_serve(sock: socket.socket) -> int:
    reader, writer = await asyncio.open_connection(sock=sock)
    init = await _receive(reader)  # ("init", scenario, options, period)
    if init is None:
        return 0
    _, scenario, options, period = init
    lines: list[tuple[str, str]] = []

    def say(text: str, style: str = "") -> None:
        mirror_line(session.backend, text, style)  # `console --attach` watchers
        lines.append((text, style))

    session = ConsoleSession(scenario, options, say)
    state = {"publishing": True, "acked": 0, "seq": 0}
    calls: set[asyncio.Task] = set()

    def flush() -> None:
        if lines:
            _send(writer, ("lines", lines[:]))
            lines.clear()

    async def serve_call(cid: int, fn: Call, args: tuple, kwargs: dict) -> None:
        try:
            value, ok = await invoke(session, fn, args, kwargs), True
        except Exception as e:
            value, ok = _portable(e), False
        flush()
        _send(writer, ("status", session.status()))  # current when the call returns
        _send(writer, ("reply", cid, ok, value))

    async def publish() -> None:
        while True:
            if session.backend is not None and not session.closed:
                session.check_alive()
                if state["publishing"]:
                    session.pass_events()  # mirrored to watchers too, as in GcsThread
                    if state["acked"] == state["seq"]:
                        state["seq"] += 1
                        flush()
                        _send(writer, ("view", state["seq"], session.view(), session.status()))
            flush()
            await asyncio.sleep(period)

    async def requests() -> None:
        while (msg := await _receive(reader)) is not None:
            if msg[0] == "call":
                t = asyncio.create_task(serve_call(*msg[1:]))
                calls.add(t)
                t.add_done_callback(calls.discard)
            elif msg[0] == "ack":
                state["acked"] = msg[1]
            elif msg[0] == "publishing":
                state["publishing"] = msg[1]
            elif msg[0] == "say":  # a line the console said: for the watchers
                mirror_line(session.backend, msg[1], msg[2])
            elif msg[0] == "stop":
                return

    error: str | None = None
    publisher = asyncio.create_task(publish())
    listener = asyncio.create_task(requests())
    try:
        await asyncio.wait({publisher, listener}, return_when=asyncio.FIRST_COMPLETED)
        if publisher.done():
            publisher.result()
    except Exception as e:
        log.exception("the console's GCS crashed")
        error = f"{type(e).__name__}: {e}"
        lines.append((f"the ground station crashed: {error}", "bold red"))
    finally:
        publisher.cancel()
        for t in calls:
            t.cancel()
        if not session.closed and session.backend is not None:
            try:  # the processes go with the console, airborne vehicles are left holding
                await asyncio.wait_for(session.shutdown(land=False), SHUTDOWN_TIMEOUT_S)
            except BaseException as e:
                log.exception("closing the backend failed")
                lines.append((f"closing the backend: {type(e).__name__}: {e}", "red"))
        with contextlib.suppress(Exception):
            flush()
            _send(writer, ("view", state["seq"] + 1, None, session.status()))
            _send(writer, ("bye", error))
            await writer.drain()
            writer.close()
        listener.cancel()
    return 0 if error is None else 3


class GcsProcess:
    """A :class:`ConsoleSession` in a process of its own, with :class:`GcsThread`'s
    interface (``view``, ``seq``, ``status``, ``take_lines``, ``call``, ``error``,
    ``on_stop``, ``publishing``, :meth:`aclose`, :meth:`stop`). :meth:`start` from the
    console's running loop; ``on_stop`` is then called on that loop."""

    def __init__(self, scenario: Scenario, options: RunOptions,
                 period: float = PUBLISH_PERIOD_S) -> None:
        self.scenario = scenario
        self.options = options
        self.period = period
        self.view: ConsoleView | None = None
        self.seq = 0
        self.status = SessionStatus(opened=False, closed=False, phase="idle", busy=False)
        self.error: BaseException | None = None
        self.on_stop: Callable[[BaseException | None], None] | None = None
        self.proc: Any = None
        self._publishing = True
        self._lines: deque[tuple[str, str]] = deque()
        self._replies: dict[int, asyncio.Future] = {}
        self._ids = 0
        self._sock: socket.socket | None = None
        self._writer: asyncio.StreamWriter | None = None
        self._reader_task: asyncio.Task | None = None
        self._done = False
        self._bye = False

    def start(self) -> None:
        """Start the GCS process (a fresh interpreter: the console's loop and threads run
        here, nothing of them is forked) and hand it the scenario."""
        ours, theirs = socket.socketpair()
        fd = theirs.fileno()
        self.logfile = Path(tempfile.gettempdir()) / f"uav-hunt-console-gcs-{os.getpid()}-{fd}.log"
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        with open(self.logfile, "wb") as log_out:
            self.proc = subprocess.Popen(
                [sys.executable, "-c",
                 "from mission.console.session import _process_entry; _process_entry()",
                 str(fd)],
                pass_fds=(fd,), stdin=subprocess.DEVNULL, stdout=log_out, stderr=log_out,
                env=env,
            )
        theirs.close()
        self._sock = ours
        self._reader_task = asyncio.get_running_loop().create_task(self._read())
        self._connected = asyncio.Event()

    @property
    def running(self) -> bool:
        return self.proc is not None and not self._done

    @property
    def publishing(self) -> bool:
        return self._publishing

    @publishing.setter
    def publishing(self, on: bool) -> None:
        self._publishing = on
        if self._writer is not None and not self._done:
            _send(self._writer, ("publishing", on))

    def take_lines(self) -> list[tuple[str, str]]:
        out = []
        while self._lines:
            out.append(self._lines.popleft())
        return out

    def mirror(self, text: str, style: str = "") -> None:
        """A line the console said, for `console --attach` watchers (the GCS publishes)."""
        if self._writer is not None and not self._done:
            _send(self._writer, ("say", text, style))

    async def call(self, fn: Call, *args: Any, **kwargs: Any) -> Any:
        if self.proc is not None and not self._done:
            await self._connected.wait()
        if self._done or self._writer is None:
            raise GcsDown(self._why())
        self._ids += 1
        fut = asyncio.get_running_loop().create_future()
        self._replies[self._ids] = fut
        _send(self._writer, ("call", self._ids, fn, args, kwargs))
        return await fut

    async def aclose(self, timeout: float = SHUTDOWN_TIMEOUT_S) -> None:
        """Ask the GCS to close its backend (no landing) and wait for the process to end."""
        if self.proc is None:
            return
        if not self._done and self._writer is not None:
            with contextlib.suppress(Exception):
                _send(self._writer, ("stop",))
            if self._reader_task is not None:
                with contextlib.suppress(Exception):
                    await asyncio.wait_for(asyncio.shield(self._reader_task), timeout)
        await asyncio.to_thread(self.stop, 5.0)

    def stop(self, timeout: float = SHUTDOWN_TIMEOUT_S) -> None:
        """Without a loop (however the console ended): closing our end is a stop for the
        GCS (EOF); wait for it to close its backend and exit, else terminate it."""
        if self.proc is None:
            return
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.shutdown(socket.SHUT_RDWR)
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.terminate()  # its children follow it (PR_SET_PDEATHSIG)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(5.0)
        if self.proc.returncode == 0:
            with contextlib.suppress(OSError):
                self.logfile.unlink()  # nothing went wrong: nothing to keep

    def _why(self) -> str:
        if self.error is not None:
            return f"the ground station stopped: {self.error}"
        return "the ground station is not running"

    async def _read(self) -> None:
        assert self._sock is not None
        error: BaseException | None = None
        try:
            reader, self._writer = await asyncio.open_connection(sock=self._sock)
            _send(self._writer, ("init", self.scenario, self.options, self.period))
            self._connected.set()
            while (msg := await _receive(reader)) is not None:
                kind = msg[0]
                if kind == "view":
                    _, seq, view, status = msg
                    if view is not None:
                        self.view = view
                    self.seq, self.status = seq, status
                    _send(self._writer, ("ack", seq))
                elif kind == "lines":
                    self._lines.extend(msg[1])
                elif kind == "status":
                    self.status = msg[1]
                elif kind == "reply":
                    _, cid, ok, value = msg
                    fut = self._replies.pop(cid, None)
                    if fut is not None and not fut.done():
                        if ok:
                            fut.set_result(value)
                        else:
                            fut.set_exception(value)
                elif kind == "bye":
                    self._bye = True
                    if msg[1] is not None:
                        error = RuntimeError(msg[1])
            if not self._bye:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    await asyncio.to_thread(self.proc.wait, 5.0)
                error = RuntimeError(f"the GCS process exited (code {self.proc.returncode}; "
                                     f"its output: {self.logfile})")
        except Exception as e:
            error = e
        finally:
            self.error = error
            self._done = True
            self._connected.set()
            for fut in self._replies.values():
                if not fut.done():
                    fut.set_exception(GcsDown(self._why()))
            self._replies.clear()
            if self.on_stop is not None:
                with contextlib.suppress(Exception):
                    self.on_stop(error)



GcsHost = GcsThread | GcsProcess


def open_gcs(scenario: Scenario, options: RunOptions, backend: Backend | None = None) -> GcsHost:
    """Where the console's ground station runs: vehicles over MAVLink (SITL, external) in a
    process of its own; in-process vehicles (models stepped by the GCS itself: no streams to
    keep) or a given backend object in a thread of this process."""
    if options.mode == "inprocess" or backend is not None:
        return GcsThread(ConsoleSession(scenario, options, lambda text, style: None))
    return GcsProcess(scenario, options)
