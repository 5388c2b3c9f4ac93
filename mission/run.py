"""One run of a scenario: pick and open the backend, fly the hunt, write the report and plots.

Policy shared by every face (command line, scripting API, console) lives here
too: :func:`speed_policy` caps the speed factor of attitude control over
MAVLink, which a Python 50 Hz loop cannot hold at higher factors.
"""

from __future__ import annotations

import asyncio
import logging
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TextIO

import numpy as np

from gcs.fleet import Fleet
from gcs.hunt.controller import ControlMode
from mission.analysis.plots import plot_all
from mission.analysis.recording import write_trajectories_csv
from mission.analysis.report import build_report, write_report_json
from mission.backends.contract import Backend, RunMode
from mission.errors import MissionError, UserError
from mission.hunt import FlightResult, HuntMission, Progress
from mission.scenario import Scenario
from world_emulator.world import max_speed_of

log = logging.getLogger(__name__)


ATTITUDE_MAX_SPEED = 2.0  # highest speed factor for attitude control over MAVLink
ABORT_TIMEOUT_S = 15.0  # wall: putting external vehicles in Hold (or landing them) on abort
AbortAction = Literal["hold", "land"]


@dataclass(frozen=True)
class RunOptions:
    """How to run a scenario: where to write, which backend, which control mode."""

    out_dir: Path
    mode: RunMode = "sitl"
    control: ControlMode | None = None  # None: the scenario's
    plots: bool = True
    progress: bool = True
    external_connections: tuple[str, ...] = ()
    # vehicles on another host: listen for each on udpin://HOST:14540+i (PX4 SITL's ports on
    # this machine's address HOST) when no external_connections are given
    listen_host: str | None = None
    # routers of other hosts the run's router links to (zenoh routes the picture between them)
    zenoh_connect: tuple[str, ...] = ()
    world: bool = True  # False: the world runs elsewhere (uav-hunt world on another host)
    on_abort: AbortAction = "hold"  # external vehicles after a fault or Ctrl-C
    # MAVLink 2 signing key (32 bytes): the fleet signs with it, the vehicles started get it.
    signing_key: bytes | None = field(default=None, repr=False)
    # zenoh config of the router the run hosts; the children's role configs sit next to it
    # (mission.backends.launcher; e.g. examples/zenoh/secure/router.json5). None: no auth, no ACL.
    zenoh_config: Path | None = None
    # the port on 127.0.0.1 of the router the run hosts (--zenoh-listen; None: a free one),
    # where `uav-hunt console --attach` watchers connect
    zenoh_listen_port: int | None = None


def speed_policy(
    scenario: Scenario, mode: RunMode, control: ControlMode | None, *, insist: bool = False
) -> tuple[Scenario, str | None]:
    """The scenario at a speed factor the run can hold, and a warning for people (or None).

    Attitude control over MAVLink runs the GCS's loop at 50 Hz of simulation time,
    50 K Hz of wall time: above :data:`ATTITUDE_MAX_SPEED` it lags and hunters
    collide. The speed is capped unless ``insist`` (the user gave a speed), which
    only warns. In-process runs are lockstep and hold any speed.
    """
    attitude = (control or scenario.control.mode) == "attitude"
    if not attitude or mode == "inprocess" or scenario.speed_factor <= ATTITUDE_MAX_SPEED:
        return scenario, None
    if insist:
        return scenario, (
            f"attitude control above speed {ATTITUDE_MAX_SPEED:g} may lag and lose the hunters"
        )
    capped = scenario.with_overrides(speed_factor=ATTITUDE_MAX_SPEED)
    return capped, (
        f"attitude control: speed factor {ATTITUDE_MAX_SPEED:g} (the GCS's 50 Hz loop "
        "cannot keep up faster; give a speed to insist)"
    )


class ProgressLine:
    """A live one-line status on a terminal (plain lines, 1 per 2 s, when not a terminal)."""

    def __init__(self, stream: TextIO = sys.stderr, min_interval_s: float = 0.2) -> None:
        self.stream = stream
        self.tty = stream.isatty()
        self.min_interval = min_interval_s if self.tty else 2.0
        self._last = 0.0
        self._width = 0

    def __call__(self, p: Progress) -> None:
        now = time.monotonic()
        if now - self._last < self.min_interval:
            return
        self._last = now
        err = p.errors[np.isfinite(p.errors)]
        goal = "start" if p.phase == "approach" else "vertex"
        if err.size:
            to_goal = f"max {np.max(err):5.2f} m, mean {np.mean(err):5.2f} m"
        else:
            to_goal = "unknown (no picture)"
        text = f"{p.phase:<8} t={p.t:6.1f} s  to {goal}: {to_goal}"
        if self.tty:
            self.stream.write("\r" + text.ljust(self._width))
            self._width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()


async def open_backend(scenario: Scenario, options: RunOptions) -> Backend:
    """The backend the options ask for, started (close it with ``await backend.close()``).

    SITL: the launcher starts router, world and vehicle processes, then the MAVLink
    backend flies them. External: the launcher starts router and world only; the
    vehicles are already running (``external_connections``, default PX4 SITL ports).
    """
    if options.mode == "inprocess":
        from mission.backends.inprocess import InProcessBackend

        return InProcessBackend(
            scenario.world_description(), scenario.vehicles.homes, scenario.vehicles.params
        )
    from mission.backends.launcher import launch
    from mission.backends.mavlink import GCS_MESSAGE_RATES, MavlinkBackend

    out = options.out_dir
    launcher = launch(
        scenario,
        out,
        vehicles=options.mode == "sitl",
        signing_key=options.signing_key,
        zenoh_config=options.zenoh_config,
        world=options.world,
        router_connect=options.zenoh_connect,
        listen_port=options.zenoh_listen_port,
    )
    try:
        k = scenario.speed_factor
        if options.external_connections:
            conns = {i + 1: c for i, c in enumerate(options.external_connections)}
            fleet = Fleet(conns, speed_factor=k, tlog_dir=out / "tlogs",
                          message_rates=GCS_MESSAGE_RATES, signing_key=options.signing_key)
        else:
            fleet = Fleet(count=scenario.vehicles.count, speed_factor=k, tlog_dir=out / "tlogs",
                          message_rates=GCS_MESSAGE_RATES, signing_key=options.signing_key,
                          host=options.listen_host or "127.0.0.1")
        if launcher.router is None:
            raise UserError("the zenoh router did not start")
        try:
            world = scenario.world_description()
            return await MavlinkBackend.connect(
                fleet,
                launcher.router,
                scenario.arena.name,
                speed_factor=k,
                launcher=launcher,
                target_id=world.target_id,
                max_target_speed=max_speed_of(world.target),
            )
        except BaseException:
            await fleet.close()
            raise
    except BaseException:
        launcher.stop()
        raise


def truth_summary(backend: Backend) -> dict[int, tuple[float, bool, int]]:
    """Per vehicle (downwash exposure s, collided, collisions), from simulation truth."""
    return {
        s: (t.downwash_exposure_s, t.collided or t.collisions > 0, t.collisions)
        for s, t in backend.truth().items()
    }


@dataclass
class _Flown:
    """What a run leaves behind even when it ends early."""

    mission: HuntMission | None = None
    truth: dict[int, tuple[float, bool, int]] | None = None


async def secure_vehicles(backend: Backend, options: RunOptions) -> None:
    """After an abort: external vehicles are left in Hold (or landed, ``on_abort``), never
    in Offboard without a stream. Processes this run started are stopped anyway."""
    if options.mode != "external":
        return
    linked = [s for s, up in backend.linked().items() if up]
    if options.on_abort == "land":
        await backend.land_all(linked)
        return
    outcomes = await asyncio.gather(*(backend.vehicle_command(s, "hold") for s in linked))
    for o in outcomes:
        (log.info if o.accepted else log.error)("on abort: %s", o)


async def _fly(
    scenario: Scenario,
    options: RunOptions,
    on_progress: Callable[[Progress], None] | None,
    flown: _Flown,
) -> None:
    backend = await open_backend(scenario, options)
    mirror = _watchable(backend, scenario, options)
    if mirror is not None:
        report_progress = on_progress

        def on_progress(p: Progress) -> None:
            mirror.progress(p.phase)
            if report_progress is not None:
                report_progress(p)

    try:
        mission = flown.mission = HuntMission(
            scenario, backend, control=options.control, on_progress=on_progress
        )
        if mirror is not None:
            mirror.mission = mission
        try:
            await mission.takeoff()
            await mission.fly_to_starts()
            await mission.hunt()
            await mission.land()
        except MissionError as e:
            mission.abort("fault", str(e), getattr(e, "sysid", None))
            await asyncio.wait_for(secure_vehicles(backend, options), ABORT_TIMEOUT_S)
            raise
        except asyncio.CancelledError:
            mission.abort("interrupted", "Ctrl-C")
            await asyncio.wait_for(secure_vehicles(backend, options), ABORT_TIMEOUT_S)
            raise
        finally:
            flown.truth = truth_summary(backend)
    finally:
        if mirror is not None:
            await mirror.stop()
        await backend.close()


def _watchable(backend: Backend, scenario: Scenario, options: RunOptions) -> Any:
    """The run's state on zenoh for `uav-hunt console --attach` watchers (a RunMirror), and
    where they connect, on stderr; None in-process (no zenoh session: nothing published)."""
    from mission.console.mirror import RunMirror, publisher_of

    publisher = publisher_of(backend)
    if publisher is None:
        return None
    endpoint = getattr(backend, "zenoh_endpoint", None)
    if endpoint:
        print(f"zenoh router {endpoint} (watch: uav-hunt console --attach --arena "
              f"{scenario.arena.name} --zenoh-connect {endpoint})", file=sys.stderr, flush=True)
    mirror = RunMirror(backend, publisher, scenario, options.control or scenario.control.mode)
    mirror.start()
    return mirror


def write_outputs(
    scenario: Scenario, result: FlightResult, truth: dict, options: RunOptions, control: str
) -> dict[str, Any]:
    """report.json, trajectories.csv and the plots into the output folder; the report.

    The report adds to :func:`build_report` how the run ended: ``outcome``
    (captured, not_captured, aborted), ``faults`` (what, sysid, t, detail),
    ``picture_lost_s``, and how late the GCS ticked: ``late_ticks`` (hunt ticks
    ``mission.hunt.LATE_TICK_S`` or more after the one before) and ``max_tick_gap_s``.
    A run that ended before its first frame gets a report of those alone.
    """
    options.out_dir.mkdir(parents=True, exist_ok=True)
    if len(result.recording):
        report = build_report(
            scenario, result.recording, wall_time_s=result.wall_time_s, truth=truth
        )
    else:
        report = {"scenario": scenario.name, "captured": False, "wall_time_s": result.wall_time_s}
    report["control"] = control
    report["mode"] = options.mode
    report["outcome"] = result.outcome
    report["faults"] = [f.as_dict() for f in result.faults]
    report["picture_lost_s"] = round(result.picture_lost_s, 3)
    report["late_ticks"] = result.late_ticks
    report["max_tick_gap_s"] = round(result.max_tick_gap_s, 3)
    write_report_json(report, options.out_dir / "report.json")
    write_trajectories_csv(result.recording, options.out_dir / "trajectories.csv")
    if options.plots and len(result.recording):
        plot_all(result.recording, scenario, report, options.out_dir)
    return report


def execute_run(scenario: Scenario, options: RunOptions) -> dict[str, Any]:
    """Fly the scenario and write report.json, trajectories.csv and the plots; the report.

    Every exit path writes them for what was flown: a fault or Ctrl-C re-raises
    after the report (``outcome`` ``aborted``) is written.
    """
    options.out_dir.mkdir(parents=True, exist_ok=True)
    line = ProgressLine() if options.progress else None
    flown = _Flown()
    control = options.control or scenario.control.mode
    try:
        asyncio.run(_fly(scenario, options, line, flown))
    except (MissionError, KeyboardInterrupt):
        if flown.mission is not None:
            write_outputs(scenario, flown.mission.result(), flown.truth or {}, options, control)
        raise
    finally:
        if line is not None:
            line.done()
    assert flown.mission is not None
    return write_outputs(scenario, flown.mission.result(), flown.truth or {}, options, control)
