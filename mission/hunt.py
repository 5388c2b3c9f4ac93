"""The hunt as a script in phases: take off, fly to the starts, hunt, land.

It flies through the backend contract (:class:`mission.backends.contract.Backend`)
only, so the same script flies vehicle processes or PX4 over MAVLink and the
in-process models. The approach is recorded but not counted in the metrics
(the recording marks the hunt window); landing is not recorded.
"""

from __future__ import annotations

import gc
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gcs.hunt.controller import (
    Command,
    ControlMode,
    HuntController,
    PositionCommand,
    hunt_obstacles,
)
from gcs.hunt.strategy import HunterState, Strategy, TargetState
from mission.analysis.recording import Recording
from mission.backends.contract import Backend, Fault, FaultKind
from mission.errors import VehicleFault
from mission.scenario import Scenario
from mission.strategies import make_strategy
from protocol.constants import ATTITUDE_SETPOINT_RATE_HZ, POSITION_SETPOINT_RATE_HZ

log = logging.getLogger(__name__)

Phase = Literal["idle", "takeoff", "approach", "hunt", "captured", "landing", "landed"]
Outcome = Literal["captured", "not_captured", "aborted"]

POSITION_RATE_HZ = POSITION_SETPOINT_RATE_HZ  # the GCS's control tick, simulation Hz
# A hunt tick this long (simulation s) after the last one is late: at least one 20 Hz
# position tick (four 50 Hz attitude ticks) missed. Warned of when it happens this often.
LATE_TICK_S = 0.1
LATE_TICKS_WARN = 10
ATTITUDE_RATE_HZ = ATTITUDE_SETPOINT_RATE_HZ
TAKEOFF_ALTITUDE_M = 2.0
START_TOLERANCE_M = 0.15
START_SPEED_MPS = 0.2
OFFBOARD_WARMUP_S = 1.5
APPROACH_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class Progress:
    """Where the mission is, for a progress line or a console."""

    phase: Phase
    t: float  # simulation s since the phase began
    errors: np.ndarray  # (N,) distance of each hunter to its goal (start or vertex)


def freeze_heap() -> None:
    """Collect, then freeze what is alive (imports, fleet, strategy) until ``gc.unfreeze``:
    the cyclic collector's full passes then scan only what was allocated since. A full pass
    over the GCS's ~135k live objects takes ~90 ms, 0.35 s of simulation at speed 4 with
    every vehicle on a stale set-point. The collection itself holds the event loop while
    the vehicles' telemetry queues: done as the approach starts, the approach catches up
    (at the hunt's start it showed as a 0.3-0.7 s late tick in every SITL run)."""
    gc.collect()
    gc.freeze()


@dataclass
class FlightResult:
    """What a flown mission leaves for the report."""

    recording: Recording
    captured: bool
    capture_time_s: float | None
    wall_time_s: float
    outcome: Outcome = "not_captured"
    faults: tuple[Fault, ...] = ()
    picture_lost_s: float = 0.0  # simulation s of the hunt flown without a fresh target
    late_ticks: int = 0  # hunt ticks that came LATE_TICK_S or more after the one before
    max_tick_gap_s: float = 0.0  # the longest simulation time between two hunt ticks


class CaptureMonitor:
    """Online capture: all within radius of their vertices for hold_s (as in metrics)."""

    def __init__(self, radius: float, hold_s: float) -> None:
        self.radius, self.hold_s = radius, hold_s
        self.since: float | None = None
        self.captured_at: float | None = None

    def update(self, t: float, errors: np.ndarray) -> bool:
        if self.captured_at is not None:
            return True
        within = errors.size > 0 and bool(np.all(np.nan_to_num(errors, nan=np.inf) <= self.radius))
        if not within:
            self.since = None
            return False
        if self.since is None:
            self.since = t
        if t - self.since >= self.hold_s - 1e-9:
            self.captured_at = t
            return True
        return False


class HuntMission:
    """The hunt in its phases, for scripts: take off, fly to the starts, hunt, land.

    ``fly_hunt`` runs them in order; a script or the console may call them itself
    (see mission.api). ``phase`` says where it is.

    A fault degrades the hunt, it does not stop it: a hunter whose link is lost (or
    whose process died) keeps its vertex in the strategy's picture but gets no
    command and does not count for capture; while the picture is stale every hunter
    holds where it is (it never chases a stale target) and the seconds are counted.
    Every fault lands in ``faults`` (and the report). ``abort`` marks a run that
    ended early.
    """

    def __init__(
        self,
        scenario: Scenario,
        backend: Backend,
        *,
        control: ControlMode | None = None,
        on_progress: Callable[[Progress], None] | None = None,
        strategy: Strategy | None = None,
    ) -> None:
        self.scenario = scenario
        self.backend = backend
        self.control: ControlMode = control or scenario.control.mode
        self.on_progress = on_progress
        self.strategy = strategy if strategy is not None else make_strategy(scenario, self.control)
        self.recording = Recording.from_scenario(scenario, capacity=4096)
        self.sysids = list(scenario.sysids)
        self.starts = np.asarray(scenario.vehicles.starts, dtype=float)
        self.monitor = CaptureMonitor(scenario.capture.radius, scenario.capture.hold_s)
        self.hunt_start: float | None = None
        self.phase: Phase = "idle"
        self.errors = np.full(len(self.sysids), np.nan)  # to each hunter's goal, m
        self.faults: list[Fault] = []
        self.picture_lost_s = 0.0
        self.late_ticks = 0
        self.max_tick_gap_s = 0.0
        self.aborted = False
        self._linked: dict[int, bool] = {}
        self._picture_ok = True
        self._wall0 = time.monotonic()

    # ---- faults ---------------------------------------------------------------------
    def fault(self, fault: Fault) -> None:
        """Record a fault (and log it)."""
        who = f"vehicle {fault.sysid}: " if fault.sysid is not None else ""
        log.warning("%s%s %s", who, fault.what, fault.detail)
        self.faults.append(fault)

    def abort(self, what: str, detail: str, sysid: int | None = None) -> None:
        """Mark the run as ended early (Ctrl-C, a fault it cannot fly on)."""
        self.aborted = True
        kind: FaultKind = "interrupted" if what == "interrupted" else "command_failed"
        self.fault(Fault(kind, self.backend.now(), sysid, detail))

    def _live(self, t: float) -> np.ndarray:
        """Poll the backend's faults and the links; which hunters are flying on (bool, (N,))."""
        for f in self.backend.check():
            self.fault(f)
        linked = self.backend.linked()
        for s in self.sysids:
            up = linked.get(s, False)
            if self._linked.get(s, True) != up:
                what: FaultKind = "link_back" if up else "link_lost"
                self.fault(Fault(what, t, s, "heartbeats back" if up else "no heartbeat"))
            self._linked[s] = up
        return np.array([self._linked[s] for s in self.sysids], dtype=bool)

    def _snapshot(self) -> tuple[list[HunterState], np.ndarray, np.ndarray]:
        hunters = self.backend.hunters()
        p = np.array([h.position for h in hunters])
        v = np.array([h.velocity for h in hunters])
        return hunters, p, v

    def _modes(self) -> list[str]:
        status = self.backend.vehicle_status()
        out = []
        for s in self.sysids:
            mode = status[s].mode if s in status else None
            out.append(mode.name.lower() if mode is not None else "")
        return out

    def _progress(self, phase: Phase, t: float, errors: np.ndarray) -> None:
        self.phase, self.errors = phase, errors
        if self.on_progress:
            self.on_progress(Progress(phase, t, errors))

    def _time_tick(self, gap: float) -> None:
        """Count a hunt tick that came late: the GCS was short of CPU (SITL: the vehicles'
        clock ran on), and every vehicle flew its last set-point for ``gap`` s."""
        self.max_tick_gap_s = max(self.max_tick_gap_s, gap)
        if gap < LATE_TICK_S:
            return
        self.late_ticks += 1
        if self.late_ticks == LATE_TICKS_WARN:
            log.warning(
                "the GCS has ticked late %d times (the latest %.2f s after the one before): "
                "the vehicles flew stale set-points; the machine is short of CPU, a lower "
                "--speed helps", self.late_ticks, gap
            )

    async def takeoff(self, altitude: float = TAKEOFF_ALTITUDE_M) -> None:
        """Arm every vehicle and take off to ``altitude`` (m above home)."""
        log.info("phase takeoff: %d vehicles to %.1f m", len(self.sysids), altitude)
        self.phase = "takeoff"
        await self.backend.takeoff_all(altitude)

    async def fly_to_starts(self, timeout_s: float = APPROACH_TIMEOUT_S) -> None:
        """Offboard position flight to the scenario's start points (not counted). The heap
        is frozen from here to the end of the hunt (:func:`freeze_heap`), or thawed again
        when the approach fails (a console lives on after a failed one)."""
        freeze_heap()
        try:
            await self._fly_to_starts(timeout_s)
        except BaseException:
            gc.unfreeze()
            raise

    async def _fly_to_starts(self, timeout_s: float) -> None:
        backend, rec, starts = self.backend, self.recording, self.starts
        cmds: dict[int, Command] = {
            s: PositionCommand(starts[i], np.zeros(3), np.zeros(3), None)
            for i, s in enumerate(self.sysids)
        }
        t_phase = backend.now()
        offboard = False
        dt = 1.0 / POSITION_RATE_HZ
        while True:
            t = backend.now()
            live = self._live(t)
            backend.command({s: c for i, (s, c) in enumerate(cmds.items()) if live[i]})
            _, p, v = self._snapshot()
            rec.append(t, "approach", p, v, starts, self._modes(), _target_position(backend), live)
            err = np.linalg.norm(p - starts, axis=1)
            self._progress("approach", t - t_phase, err)
            if not offboard and t - t_phase >= OFFBOARD_WARMUP_S:
                await backend.start_offboard_all()
                offboard = True
            speed = np.linalg.norm(v, axis=1)
            arrived = (err < START_TOLERANCE_M) & (speed < START_SPEED_MPS)
            if offboard and live.any() and np.all(arrived[live]):
                break
            if t - t_phase > timeout_s:
                worst = int(np.argmax(np.where(live, err, -np.inf)))
                raise VehicleFault(
                    self.sysids[worst],
                    f"did not reach its start point within {timeout_s:.0f} s: "
                    f"{err[worst]:.2f} m away at {speed[worst]:.2f} m/s "
                    f"(mode {self._modes()[worst] or 'unknown'}; tolerance "
                    f"{START_TOLERANCE_M} m below {START_SPEED_MPS} m/s)",
                )
            await backend.advance(dt)
        await backend.advance(dt)  # the next frame comes one tick after the last one

    async def hunt(self) -> bool:
        """Hunt until capture + hold (static target) or the time limit; True if captured."""
        try:
            return await self._hunt()
        finally:
            gc.unfreeze()  # frozen by fly_to_starts

    async def _hunt(self) -> bool:
        scenario, backend, rec = self.scenario, self.backend, self.recording
        controller = HuntController(self.strategy, self.control)
        controller.reset()
        dt = 1.0 / (POSITION_RATE_HZ if self.control == "position" else ATTITUDE_RATE_HZ)
        monitor = self.monitor
        t0 = self.hunt_start = backend.now()
        t_prev = t0 - dt
        first = True  # no set-point of the hunt sent yet: the hunt starts with the first
        log.info("phase hunt: strategy %s, control %s", scenario.strategy.name, self.control)
        hold: dict[int, Command] = {}
        nan3 = np.full(3, np.nan)
        while True:
            t = backend.now()
            self._time_tick(t - t_prev)
            live = self._live(t)
            hunters, p, v = self._snapshot()
            target = backend.target()
            if target is None or not live.any():
                # No fresh target (or nobody to command): hold where they are.
                if self._picture_ok and target is None:
                    why = backend.picture().reason or "no fresh target"
                    self.fault(Fault("picture_lost", t, None, why))
                    self._picture_ok = False
                if not hold:
                    hold = {
                        s: PositionCommand(p[i].copy(), np.zeros(3), np.zeros(3), None)
                        for i, s in enumerate(self.sysids)
                    }
                backend.command({s: c for i, (s, c) in enumerate(hold.items()) if live[i]})
                if first:
                    first = False
                    rec.mark_hunt_start(t0)
                if target is None:
                    self.picture_lost_s += max(t - t_prev, 0.0)
                t_prev = t
                no_vertex = np.full((len(self.sysids), 3), np.nan)
                rec.append(t, "hunt", p, v, no_vertex, self._modes(), None, live)
                monitor.update(t, np.full(0, np.nan))  # capture needs the picture
                self._progress("hunt", t - t0, np.full(len(self.sysids), np.nan))
                if t - t0 >= scenario.time_limit_s:
                    break
                await backend.advance(dt)
                continue
            if not self._picture_ok:
                self.fault(Fault("picture_back", t, None, "fresh target again"))
                self._picture_ok = True
            hold = {}
            obstacles = hunt_obstacles(backend.obstacles())
            # The controller integrates over the time that really passed (a busy GCS is late).
            step = min(max(t - t_prev, 1e-3), 0.2)
            t_prev = t
            replans = self.strategy.replans
            wall = time.perf_counter()
            cmds = controller.tick(t, step, hunters, target, obstacles, backend.linked())
            # Computing took simulation time in SITL (the vehicles flew on; zero in-process).
            computed = backend.flown_while_computing(time.perf_counter() - wall)
            if self.strategy.replans != replans:
                # The new trajectories start when they were ready, not when asked for.
                self.strategy.start_plan_later(computed)
            backend.command(cmds)
            if first:
                # The hunt starts when its first set-points go out, the first plan made
                # (the hunters hovered meanwhile): so it does in-process, where the models
                # wait for the GCS. Later plans are made while the hunters fly on.
                first = False
                t = t_prev = t0 = self.hunt_start = t + computed
                rec.mark_hunt_start(t0)
                p = p + v * computed  # the frame at t0, along the velocities measured
                target = TargetState(target.position + target.velocity * computed,
                                     target.velocity)
                wait = dt + computed  # the next tick is one after t0
            else:
                wait = dt
            offsets = self.strategy.vertex_offsets()
            vertices = np.array([target.position + offsets.get(s, nan3) for s in self.sysids])
            rec.append(t, "hunt", p, v, vertices, self._modes(), target.position, live)
            err = np.linalg.norm(p - vertices, axis=1)
            # Capture counts the hunters that are flying on; a lost one cannot hold a vertex.
            if monitor.captured_at is None and monitor.update(t, err[live]):
                rec.add_event(t, "captured")
                log.info("captured at %.2f s", t - t0)
            phase: Phase = "captured" if monitor.captured_at is not None else "hunt"
            self._progress(phase, t - t0, err)
            if monitor.captured_at is not None and not scenario.target_moves:
                break
            if t - t0 >= scenario.time_limit_s:
                break
            await backend.advance(wait)
        rec.mark_hunt_end(backend.now())
        return monitor.captured_at is not None

    async def land(self) -> None:
        """Land every vehicle whose link is up and wait until they have disarmed.

        A vehicle that does not land is a fault in the report; the others land anyway.
        """
        log.info("phase land")
        gc.unfreeze()  # a mission that did not get to hunt() (a fault in the approach)
        self.phase = "landing"
        try:
            await self.backend.land_all()
        except VehicleFault as e:
            self.fault(Fault("command_failed", self.backend.now(), e.sysid, str(e)))
        self.phase = "landed"

    def result(self) -> FlightResult:
        at, start = self.monitor.captured_at, self.hunt_start
        captured = at is not None and start is not None
        outcome: Outcome = "captured" if captured else "aborted" if self.aborted else "not_captured"
        return FlightResult(
            recording=self.recording,
            captured=captured,
            capture_time_s=at - start if at is not None and start is not None else None,
            wall_time_s=time.monotonic() - self._wall0,
            outcome=outcome,
            faults=tuple(self.faults),
            picture_lost_s=self.picture_lost_s,
            late_ticks=self.late_ticks,
            max_tick_gap_s=self.max_tick_gap_s,
        )


async def fly_hunt(
    scenario: Scenario,
    backend: Backend,
    *,
    control: ControlMode | None = None,
    on_progress: Callable[[Progress], None] | None = None,
    strategy: Strategy | None = None,
) -> FlightResult:
    """Fly the whole scenario on the backend; ``strategy`` defaults to the scenario's."""
    mission = HuntMission(
        scenario, backend, control=control, on_progress=on_progress, strategy=strategy
    )
    await mission.takeoff()
    await mission.fly_to_starts()
    await mission.hunt()
    await mission.land()
    return mission.result()


def _target_position(backend: Backend) -> np.ndarray | None:
    t = backend.target()
    return None if t is None else t.position
