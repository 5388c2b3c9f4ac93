"""The run report: one JSON object per run, and the comparison table (compare and demo).

:func:`build_report` returns a dict with exactly these fields::

    scenario (str), strategy (str), control (str), speed_factor (float), seed (int),
    captured (bool), capture_time_s (float | null), total_path_length_m (float),
    lower_bound_m (float | null), capture_time_bound_s (float | null),
    vehicles: [{sysid (int), path_length_m (float), final_vertex_error_m (float | null),
                downwash_exposure_s (float), collided (bool),
                rms_jerk_m_s3 (float | null)}, ...]   (in sysid order)
    min_separation_m (float | null), min_obstacle_clearance_m (float | null),
    collisions (int), downwash_exposure_s (float), mean_tracking_error_m (float | null),
    rms_jerk_m_s3 (float | null), wall_time_s (float | null)

Metric definitions: :mod:`mission.analysis.metrics`. The per-vehicle downwash and collision figures
come from simulation truth (``hunt/<arena>/truth/vehicle/<sysid>``), passed in as a mapping
``sysid -> (downwash_exposure_s, collided, collisions)`` (or anything with those attributes,
e.g. :class:`protocol.payloads.VehicleTruth`); a vehicle missing from it counts as 0 s, not
collided, 0 collisions (unknown, e.g. real hardware). ``collided`` is whether the vehicle
ever collided (``collisions > 0`` or the flag set). The top-level ``collisions`` is the sum
of the per-vehicle collision counts and ``downwash_exposure_s`` the sum of the exposures
(vehicle-seconds).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mission.analysis.metrics import Metrics, compute_metrics
from mission.analysis.recording import Recording

if TYPE_CHECKING:  # pragma: no cover
    from mission.scenario import Scenario

REPORT_FIELDS: tuple[str, ...] = (
    "scenario",
    "strategy",
    "control",
    "speed_factor",
    "seed",
    "captured",
    "capture_time_s",
    "total_path_length_m",
    "lower_bound_m",
    "capture_time_bound_s",
    "vehicles",
    "min_separation_m",
    "min_obstacle_clearance_m",
    "collisions",
    "downwash_exposure_s",
    "mean_tracking_error_m",
    "rms_jerk_m_s3",
    "wall_time_s",
)
VEHICLE_FIELDS: tuple[str, ...] = (
    "sysid",
    "path_length_m",
    "final_vertex_error_m",
    "downwash_exposure_s",
    "collided",
    "rms_jerk_m_s3",
)

# The seed paper's total trajectory lengths (m), by (scenario, strategy).
PAPER_TOTAL_LENGTH_M: dict[tuple[str, str], float] = {
    ("fig4", "pso"): 26.30,
    ("fig4", "flocking"): 36.00,
    ("fig5", "pso"): 36.07,
    ("fig5", "sliding_mode"): 57.02,
    ("fig6", "pso"): 53.94,
    ("fig6", "sliding_mode"): 65.51,
}

TruthInput = tuple[float, bool, int] | Any


def _truth(value: TruthInput | None) -> tuple[float, bool, int]:
    if value is None:
        return 0.0, False, 0
    if hasattr(value, "downwash_exposure_s"):
        exposure = float(getattr(value, "downwash_exposure_s"))  # noqa: B009 (a VehicleTruth)
        count = int(getattr(value, "collisions", 0))
        collided = bool(getattr(value, "collided", False)) or count > 0
        return exposure, collided, count
    exposure, collided, count = value
    return float(exposure), bool(collided) or int(count) > 0, int(count)


def _num(x: float | None) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def build_report(
    scenario: Scenario,
    recording: Recording,
    *,
    wall_time_s: float | None = None,
    truth: Mapping[int, TruthInput] | None = None,
    metrics: Metrics | None = None,
) -> dict[str, Any]:
    """The report of one run (fields in the module docstring). ``metrics`` defaults to
    :func:`mission.analysis.metrics.compute_metrics` of the recording."""
    m = metrics if metrics is not None else compute_metrics(recording, scenario)
    truth = truth or {}
    vehicles = []
    total_collisions = 0
    total_exposure = 0.0
    for sysid in recording.sysids:
        exposure, collided, count = _truth(truth.get(sysid))
        total_collisions += count
        total_exposure += exposure
        vehicles.append(
            {
                "sysid": int(sysid),
                "path_length_m": float(m.path_length_m.get(sysid, 0.0)),
                "final_vertex_error_m": _num(m.final_vertex_error_m.get(sysid)),
                "downwash_exposure_s": exposure,
                "collided": collided,
                "rms_jerk_m_s3": _num(m.rms_jerk_by_vehicle_m_s3.get(sysid)),
            }
        )
    return {
        "scenario": scenario.name,
        "strategy": scenario.strategy.name,
        "control": scenario.control.mode,
        "speed_factor": float(scenario.speed_factor),
        "seed": int(scenario.seed),
        "captured": bool(m.captured),
        "capture_time_s": _num(m.capture_time_s),
        "total_path_length_m": float(m.total_path_length_m),
        "lower_bound_m": _num(m.lower_bound_m),
        "capture_time_bound_s": _num(m.capture_time_bound_s),
        "vehicles": vehicles,
        "min_separation_m": _num(m.min_separation_m),
        "min_obstacle_clearance_m": _num(m.min_obstacle_clearance_m),
        "collisions": total_collisions,
        "downwash_exposure_s": total_exposure,
        "mean_tracking_error_m": _num(m.mean_tracking_error_m),
        "rms_jerk_m_s3": _num(m.rms_jerk_m_s3),
        "wall_time_s": _num(wall_time_s),
    }


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [_jsonable(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    return value


def report_json(report: Mapping[str, Any]) -> str:
    """The report as JSON text (NaN and infinities become null, indent 2)."""
    return json.dumps(_jsonable(report), indent=2, allow_nan=False) + "\n"


def write_report_json(report: Mapping[str, Any], path: str | Path) -> Path:
    path = Path(path)
    path.write_text(report_json(report))
    return path


# ---------------------------------------------------------------------------------------------
# the comparison table (``uav-hunt compare`` and ``uav-hunt demo``)

# The keys of one comparison row (:func:`mission.analysis.compare.aggregate`), in order.
COMPARE_KEYS: tuple[str, ...] = (
    "scenario",
    "strategy",
    "runs",
    "captured",
    "capture_time_s_mean",
    "capture_time_s_sd",
    "total_path_length_m_mean",
    "total_path_length_m_sd",
    "lower_bound_m",
    "length_over_bound_mean",
    "capture_time_bound_s",
    "min_separation_m_min",
    "collisions",
    "rms_jerk_m_s3_mean",
    "late_ticks",
    "paper_total_path_length_m",
)

# (header, key) of each table column; every key of COMPARE_KEYS has one column.
TABLE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("scenario", "scenario"),
    ("strategy", "strategy"),
    ("runs", "runs"),
    ("captured", "captured"),
    ("capture s", "capture_time_s_mean"),
    ("capture sd", "capture_time_s_sd"),
    ("length m", "total_path_length_m_mean"),
    ("length sd", "total_path_length_m_sd"),
    ("bound m", "lower_bound_m"),
    ("length/bound", "length_over_bound_mean"),
    ("time bound s", "capture_time_bound_s"),
    ("min sep m", "min_separation_m_min"),
    ("collisions", "collisions"),
    ("rms jerk m/s3", "rms_jerk_m_s3_mean"),
    ("late ticks", "late_ticks"),
    ("paper m", "paper_total_path_length_m"),
)
TABLE_DIGITS = 3  # the rows' floats are rounded to this many decimals: the table shows them


def _cell(x: Any, digits: int = TABLE_DIGITS) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return f"{x:.{digits}f}" if math.isfinite(x) else "-"
    return str(x)


def format_table(rows: Sequence[Mapping[str, Any]], *, markdown: bool = False) -> str:
    """The comparison table, one line per row (:data:`COMPARE_KEYS`), columns
    :data:`TABLE_COLUMNS`: fixed-width text, or a GitHub markdown table. Floats print with
    :data:`TABLE_DIGITS` decimals (the rows carry them rounded so, so the table shows exactly
    the rows' numbers); None prints as ``-``. The one table of ``compare`` and ``demo``."""
    headers = [h for h, _ in TABLE_COLUMNS]
    body = [[_cell(row.get(key)) for _, key in TABLE_COLUMNS] for row in rows]
    if markdown:
        out = ["| " + " | ".join(headers) + " |"]
        out.append("|" + "|".join(["---"] * 2 + ["---:"] * (len(headers) - 2)) + "|")
        out.extend("| " + " | ".join(r) + " |" for r in body)
        return "\n".join(out) + "\n"
    widths = [max(len(h), *(len(r[j]) for r in body)) if body else len(h)
              for j, h in enumerate(headers)]

    def line(cells: Sequence[str]) -> str:
        left = [c.ljust(w) for c, w in zip(cells[:2], widths[:2], strict=True)]
        rest = [c.rjust(w) for c, w in zip(cells[2:], widths[2:], strict=True)]
        return "  ".join([*left, *rest]).rstrip()

    out = [line(headers), line(["-" * w for w in widths])]
    out.extend(line(r) for r in body)
    return "\n".join(out) + "\n"
