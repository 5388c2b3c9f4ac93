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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from gcs.fleet import Fleet
from gcs.hunt.controller import ControlMode
from mission.analysis.plots import plot_all
from mission.analysis.recording import write_trajectories_csv
from mission.analysis.report import build_report, write_report_json
from mission.backends.contract import Backend, RunMode
from mission.errors import UserError
from mission.hunt import FlightResult, Progress, fly_hunt
from mission.scenario import Scenario

log = logging.getLogger(__name__)


ATTITUDE_MAX_SPEED = 2.0  # highest speed factor for attitude control over MAVLink


@dataclass(frozen=True)
class RunOptions:
    """How to run a scenario: where to write, which backend, which control mode."""

    out_dir: Path
    mode: RunMode = "sitl"
    control: ControlMode | None = None  # None: the scenario's
    plots: bool = True
    progress: bool = True
    external_connections: tuple[str, ...] = ()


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
        err = np.nan_to_num(p.errors, nan=np.inf)
        goal = "start" if p.phase == "approach" else "vertex"
        text = (
            f"{p.phase:<8} t={p.t:6.1f} s  to {goal}: max {np.max(err):5.2f} m, "
            f"mean {np.mean(err):5.2f} m"
        )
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
    launcher = launch(scenario, out, vehicles=options.mode == "sitl")
    try:
        k = scenario.speed_factor
        if options.external_connections:
            conns = {i + 1: c for i, c in enumerate(options.external_connections)}
            fleet = Fleet(conns, speed_factor=k, tlog_dir=out / "tlogs",
                          message_rates=GCS_MESSAGE_RATES)
        else:
            fleet = Fleet(count=scenario.vehicles.count, speed_factor=k, tlog_dir=out / "tlogs",
                          message_rates=GCS_MESSAGE_RATES)
        if launcher.router is None:
            raise UserError("the zenoh router did not start")
        try:
            return await MavlinkBackend.connect(
                fleet, launcher.router, scenario.arena.name, speed_factor=k, launcher=launcher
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


async def _fly(
    scenario: Scenario, options: RunOptions, on_progress: Callable[[Progress], None] | None
) -> tuple[FlightResult, dict]:
    backend = await open_backend(scenario, options)
    try:
        result = await fly_hunt(
            scenario, backend, control=options.control, on_progress=on_progress
        )
        truth = truth_summary(backend)
    finally:
        await backend.close()
    return result, truth


def write_outputs(
    scenario: Scenario, result: FlightResult, truth: dict, options: RunOptions, control: str
) -> dict[str, Any]:
    """report.json, trajectories.csv and the plots into the output folder; the report."""
    options.out_dir.mkdir(parents=True, exist_ok=True)
    report = build_report(scenario, result.recording, wall_time_s=result.wall_time_s, truth=truth)
    report["control"] = control
    report["mode"] = options.mode
    write_report_json(report, options.out_dir / "report.json")
    write_trajectories_csv(result.recording, options.out_dir / "trajectories.csv")
    if options.plots:
        plot_all(result.recording, scenario, report, options.out_dir)
    return report


def execute_run(scenario: Scenario, options: RunOptions) -> dict[str, Any]:
    """Fly the scenario and write report.json, trajectories.csv and the plots; the report."""
    options.out_dir.mkdir(parents=True, exist_ok=True)
    line = ProgressLine() if options.progress else None
    try:
        result, truth = asyncio.run(_fly(scenario, options, line))
    finally:
        if line is not None:
            line.done()
    return write_outputs(scenario, result, truth, options, options.control or scenario.control.mode)
