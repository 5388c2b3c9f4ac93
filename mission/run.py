"""One run of a scenario: pick the backend, fly the hunt, write the report and plots."""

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

from mission.analysis.plots import plot_all
from mission.analysis.recording import write_trajectories_csv
from mission.analysis.report import build_report, write_report_json
from mission.hunt import FlightResult, Progress, fly_hunt
from mission.scenario import Scenario

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunOptions:
    out_dir: Path
    mode: str = "sitl"  # sitl | inprocess | external
    control: str | None = None
    plots: bool = True
    progress: bool = True
    external_connections: tuple[str, ...] = ()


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


async def open_backend(scenario: Scenario, options: RunOptions):
    """The backend the options ask for, started (close it with ``await backend.close()``)."""
    if options.mode == "inprocess":
        from mission.backends.inprocess import InProcessBackend

        return InProcessBackend(
            scenario.world_description(), scenario.vehicles.homes, scenario.vehicles.params
        )
    from mission.backends.mavlink import SitlBackend

    return await SitlBackend.start(
        scenario,
        options.out_dir,
        external=options.mode == "external",
        connections=options.external_connections,
    )


def truth_summary(backend) -> dict[int, tuple[float, bool, int]]:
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
            scenario,
            backend,
            control=options.control,  # type: ignore[arg-type]
            on_progress=on_progress,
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
