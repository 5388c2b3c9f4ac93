"""``uav-hunt compare``: every scenario x strategy x seed, one table.

:func:`run_compare` flies each run with :func:`mission.run.execute_run` into its own folder
``OUT/<scenario>/<strategy>/seed-<k>/`` (report.json, trajectories.csv, plots). In-process
runs go to a :class:`concurrent.futures.ProcessPoolExecutor` of ``jobs`` workers (lockstep
runs are deterministic, so the rows do not depend on ``jobs``); SITL and external runs fly
one at a time in this process (they start their own processes and ports). Seeds are
``1..seeds``. A rich progress bar over the runs (with the time left) goes to stderr.

:func:`aggregate` turns the reports into one row per scenario x strategy with exactly
:data:`mission.analysis.report.COMPARE_KEYS`:

- ``runs``: how many runs; ``captured``: how many of them captured;
- ``capture_time_s_mean`` / ``_sd``: over the captured runs (None if none);
- ``total_path_length_m_mean`` / ``_sd``: over all runs;
- sd is the sample standard deviation (ddof 1), 0.0 for a single value;
- ``lower_bound_m``, ``capture_time_bound_s``, ``rms_jerk_m_s3_mean``: means over the runs
  that have one (the bounds differ between seeds only by where the hunters were at the hunt
  start); ``length_over_bound_mean``: the mean over runs of length / bound;
- ``min_separation_m_min``: the smallest over the runs; ``collisions``: the sum;
- ``late_ticks``: the sum of the runs' hunt ticks that came late (the GCS was short of CPU;
  SITL only, 0 in-process): a row with many flew stale set-points, not the strategy;
- ``paper_total_path_length_m``: :data:`mission.analysis.report.PAPER_TOTAL_LENGTH_M` for
  the scenario and strategy, None where the paper gives none.

Floats are rounded to :data:`mission.analysis.report.TABLE_DIGITS` decimals, so
``compare.md`` (the same :func:`mission.analysis.report.format_table`) shows exactly the
numbers of ``compare.json``. :func:`write_compare` writes compare.json, compare.md and
compare.png (per scenario: the strategies' top views of seed 1 side by side, then bar
charts of length / bound and capture time with the seeds' sd as error bars).
"""

from __future__ import annotations

import json
import os
import statistics
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gcs.hunt.controller import ControlMode
from mission.analysis.report import (
    COMPARE_KEYS,
    PAPER_TOTAL_LENGTH_M,
    TABLE_DIGITS,
    format_table,
)
from mission.backends.contract import RunMode

DEFAULT_STRATEGIES = ("pso", "flocking", "sliding_mode")


@dataclass(frozen=True)
class RunSpec:
    """One run of the comparison (picklable: it crosses to a worker process)."""

    scenario: str  # a shipped name or a scenario file
    strategy: str
    seed: int
    out_dir: Path
    mode: RunMode = "inprocess"
    control: ControlMode | None = None
    plots: bool = True
    speed: float | None = None  # the simulation speed factor (None: the scenario's)


def run_dir(out: Path, scenario: str, strategy: str, seed: int) -> Path:
    return Path(out) / Path(scenario).stem / strategy / f"seed-{seed}"


def plan_runs(
    scenarios: Sequence[str],
    strategies: Sequence[str],
    seeds: int,
    out: Path,
    *,
    mode: RunMode = "inprocess",
    control: ControlMode | None = None,
    plots: bool = True,
    speed: float | None = None,
) -> list[RunSpec]:
    """Every scenario x strategy x seed (seeds 1..``seeds``), in that order."""
    return [
        RunSpec(sc, st, k, run_dir(out, sc, st, k), mode, control, plots, speed)
        for sc in scenarios
        for st in strategies
        for k in range(1, seeds + 1)
    ]


def load_run_scenario(spec: RunSpec):
    """The scenario of a run spec, overrides applied and the speed policy enforced."""
    from mission.run import speed_policy
    from mission.scenario import find_scenario, load_scenario

    scenario = load_scenario(find_scenario(spec.scenario)).with_overrides(
        strategy=spec.strategy, control=spec.control, seed=spec.seed, speed_factor=spec.speed
    )
    scenario, _ = speed_policy(scenario, spec.mode, spec.control, insist=spec.speed is not None)
    return scenario


def execute_spec(spec: RunSpec) -> dict[str, Any]:
    """Fly one run into its folder (:func:`mission.run.execute_run`); its report."""
    from mission.run import RunOptions, execute_run

    scenario = load_run_scenario(spec)
    options = RunOptions(
        out_dir=spec.out_dir,
        mode=spec.mode,
        control=spec.control,
        plots=spec.plots,
        progress=False,
    )
    return execute_run(scenario, options)


def _progress_bar():
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=False,
    )


def execute_specs(
    specs: Sequence[RunSpec],
    jobs: int | None = None,
    *,
    progress: bool = True,
    on_report: Callable[[RunSpec, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """The reports of ``specs``, in their order. In-process specs in ``jobs`` worker
    processes (default: the number of cores; 1: in this process), the others in turn."""
    jobs = jobs or os.cpu_count() or 1
    reports: list[dict[str, Any] | None] = [None] * len(specs)
    bar = _progress_bar() if progress else None
    task = bar.add_task("runs", total=len(specs)) if bar is not None else None

    def done(i: int, report: dict[str, Any]) -> None:
        reports[i] = report
        if on_report is not None:
            on_report(specs[i], report)
        if bar is not None:
            s = specs[i]
            bar.update(task, advance=1, description=f"{Path(s.scenario).stem} {s.strategy} "
                       f"seed {s.seed}")

    if bar is not None:
        bar.start()
    try:
        parallel = [i for i, s in enumerate(specs) if s.mode == "inprocess"]
        serial = [i for i, s in enumerate(specs) if s.mode != "inprocess"]
        if jobs > 1 and len(parallel) > 1:
            with ProcessPoolExecutor(max_workers=min(jobs, len(parallel))) as pool:
                futures = {pool.submit(execute_spec, specs[i]): i for i in parallel}
                for fut in as_completed(futures):
                    done(futures[fut], fut.result())
        else:
            serial = parallel + serial
            serial.sort()
        for i in serial:
            done(i, execute_spec(specs[i]))
    finally:
        if bar is not None:
            bar.stop()
    return [r for r in reports if r is not None]


def _round(x: float | None) -> float | None:
    if x is None or not np.isfinite(x):
        return None
    return round(float(x), TABLE_DIGITS)


def _mean(values: Iterable[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None]
    return _round(statistics.fmean(v)) if v else None


def _sd(values: Iterable[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None]
    if not v:
        return None
    return _round(statistics.stdev(v)) if len(v) > 1 else 0.0


def _ratio(report: Mapping[str, Any]) -> float | None:
    bound = report.get("lower_bound_m")
    return report["total_path_length_m"] / bound if bound else None


def aggregate(reports: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per scenario x strategy (in first-seen order), keys :data:`COMPARE_KEYS`."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in reports:
        groups.setdefault((str(r["scenario"]), str(r["strategy"])), []).append(r)
    rows = []
    for (scenario, strategy), rs in groups.items():
        captured = [r for r in rs if r["captured"]]
        seps = [r["min_separation_m"] for r in rs if r.get("min_separation_m") is not None]
        row = {
            "scenario": scenario,
            "strategy": strategy,
            "runs": len(rs),
            "captured": len(captured),
            "capture_time_s_mean": _mean(r["capture_time_s"] for r in captured),
            "capture_time_s_sd": _sd(r["capture_time_s"] for r in captured),
            "total_path_length_m_mean": _mean(r["total_path_length_m"] for r in rs),
            "total_path_length_m_sd": _sd(r["total_path_length_m"] for r in rs),
            "lower_bound_m": _mean(r.get("lower_bound_m") for r in rs),
            "length_over_bound_mean": _mean(_ratio(r) for r in rs),
            "capture_time_bound_s": _mean(r.get("capture_time_bound_s") for r in rs),
            "min_separation_m_min": _round(min(seps)) if seps else None,
            "collisions": int(sum(int(r.get("collisions", 0)) for r in rs)),
            "rms_jerk_m_s3_mean": _mean(r.get("rms_jerk_m_s3") for r in rs),
            "late_ticks": int(sum(int(r.get("late_ticks", 0)) for r in rs)),
            "paper_total_path_length_m": PAPER_TOTAL_LENGTH_M.get((scenario, strategy)),
        }
        assert tuple(row) == COMPARE_KEYS
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------------------------
# compare.png


def _top_view_of(spec: RunSpec, report: Mapping[str, Any], ax: Any) -> None:
    from mission.analysis.plots import draw_top_view
    from mission.analysis.recording import read_trajectories_csv

    scenario = load_run_scenario(spec)
    world = scenario.world_description()
    rec = read_trajectories_csv(spec.out_dir / "trajectories.csv", world.obstacles, world.bounds)
    # The CSV has no target: the formations are centred on it, so it is the vertices' mean.
    target = np.nanmean(rec.vertices, axis=1) if rec.n_vehicles > 1 else None
    if target is not None:
        target = target[rec.hunt_mask()]
    draw_top_view(ax, rec, report, target=target)
    cap = report.get("capture_time_s")
    ax.set_title(
        f"{report['strategy']}: {report['total_path_length_m']:.2f} m, "
        + (f"{cap:.1f} s" if cap is not None else "not captured"),
        fontsize=9,
    )
    ax.set_xlabel("x east (m)", fontsize=8)
    ax.set_ylabel("y north (m)", fontsize=8)
    ax.tick_params(labelsize=7)


def plot_compare(
    specs: Sequence[RunSpec], reports: Sequence[Mapping[str, Any]], path: str | Path
) -> Path:
    """compare.png (see the module docstring)."""
    from matplotlib.figure import Figure

    from mission.analysis.plots import _colours, _save

    by_scenario: dict[str, dict[str, list[tuple[RunSpec, Mapping[str, Any]]]]] = {}
    for spec, rep in zip(specs, reports, strict=True):
        by_scenario.setdefault(str(rep["scenario"]), {}).setdefault(
            str(rep["strategy"]), []
        ).append((spec, rep))
    n_rows = max(len(by_scenario), 1)
    n_strat = max((len(v) for v in by_scenario.values()), default=1)
    n_cols = n_strat + 2
    fig = Figure(figsize=(3.4 * n_cols, 3.4 * n_rows))
    colours = _colours(max(n_strat, 1))
    for r, (scenario, strategies) in enumerate(by_scenario.items()):
        names = list(strategies)
        for c, name in enumerate(names):
            ax = fig.add_subplot(n_rows, n_cols, r * n_cols + c + 1)
            spec, rep = strategies[name][0]
            _top_view_of(spec, rep, ax)
            if c == 0:
                ax.annotate(scenario, (0.02, 0.97), xycoords="axes fraction", fontsize=10,
                            va="top", weight="bold")
        ratios = [[x for x in (_ratio(rep) for _, rep in strategies[n]) if x is not None]
                  for n in names]
        times = [[rep["capture_time_s"] for _, rep in strategies[n] if rep["captured"]]
                 for n in names]
        for k, (values, label) in enumerate(
            ((ratios, "length / bound"), (times, "capture time (s)"))
        ):
            ax = fig.add_subplot(n_rows, n_cols, r * n_cols + n_strat + k + 1)
            means = [float(np.mean(v)) if v else 0.0 for v in values]
            sds = [float(np.std(v, ddof=1)) if len(v) > 1 else 0.0 for v in values]
            x = np.arange(len(names))
            ax.bar(x, means, yerr=sds, capsize=4, color=colours[: len(names)])
            ax.set_xticks(x, names, fontsize=7, rotation=15)
            ax.set_title(f"{scenario}: {label}", fontsize=9)
            ax.tick_params(labelsize=7)
            if k == 0:
                ax.axhline(1.0, color="k", lw=0.8, ls="--")
                ax.set_ylim(bottom=min([0.9, *[m - 0.05 for m in means if m]]))
            ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return _save(fig, Path(path))


# ---------------------------------------------------------------------------------------------
# the whole command


def write_compare(
    rows: Sequence[Mapping[str, Any]],
    out: Path,
    specs: Sequence[RunSpec] | None = None,
    reports: Sequence[Mapping[str, Any]] | None = None,
) -> list[Path]:
    """compare.json, compare.md and (with the runs) compare.png into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "compare.json", out / "compare.md"]
    paths[0].write_text(json.dumps(list(rows), indent=2, allow_nan=False) + "\n")
    paths[1].write_text(format_table(rows, markdown=True))
    if specs is not None and reports is not None:
        paths.append(plot_compare(specs, reports, out / "compare.png"))
    return paths


def run_compare(
    scenarios: Sequence[str],
    strategies: Sequence[str] = DEFAULT_STRATEGIES,
    seeds: int = 1,
    out: Path = Path("runs/compare"),
    *,
    mode: RunMode = "inprocess",
    control: ControlMode | None = None,
    jobs: int | None = None,
    progress: bool = True,
    plots: bool = True,
    speed: float | None = None,
) -> list[dict[str, Any]]:
    """Fly every run, write the three files into ``out``; the rows."""
    specs = plan_runs(
        scenarios, strategies, seeds, out, mode=mode, control=control, plots=plots, speed=speed
    )
    reports = execute_specs(specs, jobs, progress=progress)
    rows = aggregate(reports)
    write_compare(rows, out, specs, reports)
    return rows


def print_table(rows: Sequence[Mapping[str, Any]], stream=None) -> None:
    (stream or sys.stdout).write(format_table(rows))
