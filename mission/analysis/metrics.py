"""Metrics of a run, pure: a :class:`~mission.analysis.recording.Recording` and its
Scenario in, numbers out.

Only frames inside the hunt window (``Recording.hunt_mask``: from ``hunt_start_t``, after
the vehicles reached their starts, to ``hunt_end_t``) count. Definitions:

- vertex error of hunter i at frame k: ``|p_i(t_k) - v_i(t_k)|``, its position against the
  vertex it was assigned at that frame (NaN while it has none; NaN is never "within").
- **captured**: at some frame every live hunter (``Recording.live``: its link up; at least
  one) is within ``capture.radius`` of its vertex, and
  that has held at every frame for at least ``capture.hold_s``. The condition is checked at
  the recorded frames: a run of consecutive frames t_a .. t_b all within, t_b - t_a >= hold_s.
- **capture_time_s** = t_b - hunt_start_t, the first time the hold condition had been
  satisfied for ``hold_s`` (when an online detector would declare the capture);
  ``capture_began_s`` = t_a - hunt_start_t, when that hold window began. None if not captured.
- **path_length_m** per hunter: the polyline length of its recorded positions from the first
  hunt frame to the capture frame t_b (to the last hunt frame if not captured); missing
  (NaN) positions are bridged by the last known one. **total_path_length_m** is their sum
  (the paper's "total trajectory length").
- **final_vertex_error_m** per hunter: its vertex error at the last hunt frame that has one.
- **lower_bound_m**: the sum over hunters of the shortest path from its position at the
  first hunt frame to its vertex at the first hunt frame where the vertices are known (if
  none ever are: the scenario's formation around the first known target position, assigned
  with the paper's cosine rule). Around *static vertical cylinders* it is exact for a
  vehicle that does not collide: each cylinder grown by the contact radius
  (:data:`protocol.constants.VEHICLE_RADIUS_M`, 0.25 m, the distance from the centre to a
  surface at which the emulator declares a collision; bare, the bound was 0.11 m shorter on
  Fig. 6 and out of reach), then
  :func:`gcs.hunt.obstacles.shortest_path_around_cylinders`, tangent-arc-tangent in xy with z
  linear in arc length. Other obstacles (spheres, boxes, moving ones) are
  ignored, which keeps it a lower bound but not a tight one; with none of those cylinders it
  is the sum of straight lines. ``lower_bound_note`` says which applied
  (``lower_bound_exact`` is False whenever any obstacle was ignored or a path could not be
  solved exactly and fell back to the straight line).
- **capture_time_bound_s**: the time-optimal capture bound under the scenario's ``v_max``
  and ``a_max``. Each hunter's minimum time over its lower-bound path (length ``d``, the
  same paths as ``lower_bound_m``), from rest to rest along a straight line of that length:
  ``2 sqrt(d / a_max)`` when it never reaches ``v_max`` (``d <= v_max**2 / a_max``), else
  ``d / v_max + v_max / a_max``; the slowest hunter's time plus ``capture.hold_s``. (A curved
  path cannot be faster than the straight line of its length, so this stays a bound.) For a
  *moving target* the vertex moves while a hunter flies to it: each hunter's time is the
  first recorded hunt frame ``t_k`` at which the rest-to-rest time over its shortest path
  (as above) from its hunt-start position to its vertex *as recorded at t_k* is at most
  ``t_k - hunt_start_t`` (an intercept bound; it ignores matching the vertex's velocity on
  arrival, a small effect at the figures' target speeds); no such frame: None. None
  whenever ``lower_bound_m`` is None.
- **rms_jerk_m_s3** per hunter: the RMS of the norm of the jerk of its recorded positions
  over the hunt window. The positions (NaN bridged) are linearly resampled on a uniform
  grid of step :data:`JERK_STEP_S` = 0.2 s (the paper's dt) from the hunt start, and the
  jerk is the third finite difference ``(p3 - 3 p2 + 3 p1 - p0) / h**3`` (exact for a
  cubic; the resampling step is the filter: it averages out sample jitter and sensor noise
  that a third difference at the recording's own 20 Hz would amplify 64 times more). The
  run's ``rms_jerk_m_s3`` is the RMS over every hunter and grid point (None with fewer than
  four grid points).
- **min_separation_m**: the minimum centre-to-centre distance between any two hunters over
  the hunt window (None for one hunter).
- **min_obstacle_clearance_m**: the minimum over the hunt window, hunters and obstacles of
  the distance from the hunter's *centre* to the obstacle's *surface* (negative inside; the
  vehicle radius is not subtracted; moving obstacles where they were at each frame). None
  without obstacles.
- **mean_tracking_error_m**: for a moving target, the mean vertex error over hunters and
  the frames after the capture frame t_b; None for a static target, when not captured, or
  with no frame after the capture.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from gcs.hunt.allocation import assign_vertices
from gcs.hunt.obstacles import (
    Cylinder,
    from_payload,
    inflated,
    shortest_path_around_cylinders,
    signed_distance,
)
from mission.analysis.recording import Recording
from protocol.constants import VEHICLE_RADIUS_M
from world_emulator.world import obstacle_at

if TYPE_CHECKING:  # pragma: no cover
    from mission.scenario import Scenario

log = logging.getLogger(__name__)
_TOL = 1e-9
JERK_STEP_S = 0.2  # the finite-difference step of the jerk (s): see the module docstring


@dataclass(frozen=True)
class Metrics:
    """See the module docstring. Per-vehicle mappings are keyed by sysid."""

    captured: bool
    capture_time_s: float | None
    capture_began_s: float | None
    hunt_start_t: float | None
    hunt_duration_s: float
    total_path_length_m: float
    path_length_m: dict[int, float] = field(default_factory=dict)
    final_vertex_error_m: dict[int, float | None] = field(default_factory=dict)
    lower_bound_m: float | None = None
    lower_bound_exact: bool = False
    lower_bound_note: str = ""
    min_separation_m: float | None = None
    min_obstacle_clearance_m: float | None = None
    mean_tracking_error_m: float | None = None
    capture_time_bound_s: float | None = None
    rms_jerk_m_s3: float | None = None
    rms_jerk_by_vehicle_m_s3: dict[int, float | None] = field(default_factory=dict)


def vertex_errors(recording: Recording) -> np.ndarray:
    """(T, N) distance of each hunter to its assigned vertex at every frame (NaN without one)."""
    return np.linalg.norm(recording.positions - recording.vertices, axis=2)


def _forward_fill(p: np.ndarray) -> np.ndarray:
    """(H, N, 3) with NaN rows replaced by the last finite row of the same hunter (leading
    NaN rows by the first finite one)."""
    ok = np.all(np.isfinite(p), axis=2)  # (H, N)
    if ok.all():
        return p
    h = p.shape[0]
    idx = np.where(ok, np.arange(h)[:, None], -1)
    idx = np.maximum.accumulate(idx, axis=0)
    first = np.argmax(ok, axis=0)  # first finite frame per hunter (0 if none)
    idx = np.where(idx < 0, first[None, :], idx)
    return p[idx, np.arange(p.shape[1])[None, :]]


def path_lengths(positions: np.ndarray) -> np.ndarray:
    """(N,) polyline length of (H, N, 3) positions, NaN rows bridged."""
    p = _forward_fill(np.asarray(positions, dtype=float))
    if p.shape[0] < 2:
        return np.zeros(p.shape[1])
    seg = np.linalg.norm(np.diff(p, axis=0), axis=2)
    return np.nansum(seg, axis=0)


def _capture(
    times: np.ndarray, errors: np.ndarray, radius: float, hold_s: float
) -> tuple[int | None, int | None]:
    """(index of t_a, index of t_b) of the first completed hold, or (None, None)."""
    if times.size == 0:
        return None, None
    with np.errstate(invalid="ignore"):
        within = np.all(errors <= radius, axis=1)
    prev = np.concatenate([[False], within[:-1]])
    starts = within & ~prev
    run_start = np.maximum.accumulate(np.where(starts, np.arange(times.size), -1))
    held = within & (run_start >= 0)
    held &= times - times[np.maximum(run_start, 0)] >= hold_s - _TOL
    hits = np.flatnonzero(held)
    if hits.size == 0:
        return None, None
    b = int(hits[0])
    return int(run_start[b]), b


def min_travel_time(d: float | np.ndarray, v_max: float, a_max: float) -> np.ndarray:
    """Minimum time (s) to travel ``d`` (m) from rest to rest under ``v_max``, ``a_max``:
    ``2 sqrt(d / a)`` when ``v_max`` is never reached (``d <= v**2 / a``), else
    ``d / v + v / a``."""
    d = np.maximum(np.asarray(d, dtype=float), 0.0)
    short = d <= v_max * v_max / a_max
    return np.where(short, 2.0 * np.sqrt(d / a_max), d / v_max + v_max / a_max)


def _static_cylinders(recording: Recording, t0: float) -> tuple[list[Cylinder], int]:
    cylinders: list[Cylinder] = []
    ignored = 0
    for o in recording.obstacles_at(t0):
        if o.kind == "cylinder" and not o.is_moving:
            # a vehicle's centre stays VEHICLE_RADIUS_M off the surface or it collides
            cylinders.append(inflated(from_payload(o), VEHICLE_RADIUS_M))  # type: ignore[arg-type]
        else:
            ignored += 1
    return cylinders, ignored


def _shortest(start: np.ndarray, goal: np.ndarray, cylinders: list[Cylinder]) -> float:
    try:
        return float(shortest_path_around_cylinders(start, goal, cylinders))
    except ValueError:
        return float(np.linalg.norm(goal - start))


def _capture_time_bound(
    recording: Recording, scenario: Scenario, idx: np.ndarray, distances: np.ndarray
) -> float | None:
    """:data:`capture_time_bound_s` (module docstring), from the lower bound's paths."""
    v_max, a_max = float(scenario.limits.v_max), float(scenario.limits.a_max)
    hold = float(scenario.capture.hold_s)
    if not scenario.target_moves:
        return float(np.max(min_travel_time(distances, v_max, a_max))) + hold
    times = recording.times[idx]
    starts = recording.positions[idx[0]]
    vertices = recording.vertices[idx]
    t0 = float(times[0])
    cylinders, _ = _static_cylinders(recording, t0)
    worst = 0.0
    for i in range(starts.shape[0]):
        found = None
        for k in range(times.size):
            goal = vertices[k, i]
            if not np.all(np.isfinite(goal)):
                continue
            d = _shortest(starts[i], goal, cylinders)
            if float(min_travel_time(d, v_max, a_max)) <= times[k] - t0 + _TOL:
                found = float(times[k] - t0)
                break
        if found is None:
            return None
        worst = max(worst, found)
    return worst + hold


def _lower_bound(
    recording: Recording, scenario: Scenario, idx: np.ndarray
) -> tuple[float | None, bool, str, np.ndarray | None]:
    positions = recording.positions[idx]
    vertices = recording.vertices[idx]
    starts = positions[0]
    if not np.all(np.isfinite(starts)):
        return None, False, "hunter positions unknown at the hunt start", None
    known = np.flatnonzero(np.all(np.isfinite(vertices), axis=(1, 2)))
    if known.size:
        goals = vertices[known[0]]
        source = "the recorded vertices"
    else:
        targets = recording.targets[idx]
        have = np.flatnonzero(np.all(np.isfinite(targets), axis=1))
        if have.size == 0:
            return None, False, "no vertices and no target recorded", None
        target = targets[have[0]]
        verts = scenario.formation.vertices(target, recording.n_vehicles)
        goals = verts[assign_vertices(starts, verts, target)]
        source = "the formation around the first target position (cosine assignment)"
    t0 = float(recording.times[idx[0]])
    cylinders, ignored = _static_cylinders(recording, t0)
    distances = np.zeros(len(starts))
    fallbacks: list[str] = []
    for i in range(len(starts)):
        try:
            distances[i] = shortest_path_around_cylinders(starts[i], goals[i], cylinders)
        except ValueError as exc:
            fallbacks.append(f"sysid {recording.sysids[i]}: {exc}")
            distances[i] = float(np.linalg.norm(goals[i] - starts[i]))
    total = float(distances.sum())
    if not cylinders:
        note = "straight lines"
    else:
        note = "exact shortest paths around static vertical cylinders"
    if ignored:
        note += f"; {ignored} other obstacle(s) (sphere, box or moving) ignored: not tight"
    if fallbacks:
        note += "; straight line for " + "; ".join(fallbacks)
    note += f"; goals: {source}"
    exact = not ignored and not fallbacks
    return total, exact, note, distances


def jerk(times: np.ndarray, positions: np.ndarray, step: float = JERK_STEP_S) -> np.ndarray:
    """(G-3, N) jerk norm of (H, N, 3) positions at ``times`` (H,): linear resampling on a
    uniform grid of ``step`` from ``times[0]``, then the third finite difference. Empty
    (0, N) with fewer than four grid points."""
    p = _forward_fill(np.asarray(positions, dtype=float))
    n = p.shape[1]
    if times.size < 2 or not np.all(np.isfinite(p)):
        return np.zeros((0, n))
    span = float(times[-1] - times[0])
    g = int(math.floor(span / step + _TOL)) + 1
    if g < 4:
        return np.zeros((0, n))
    grid = times[0] + step * np.arange(g)
    res = np.empty((g, n, 3))
    for i in range(n):
        for c in range(3):
            res[:, i, c] = np.interp(grid, times, p[:, i, c])
    j = (res[3:] - 3.0 * res[2:-1] + 3.0 * res[1:-2] - res[:-3]) / step**3
    return np.linalg.norm(j, axis=2)


def _clearance(recording: Recording, idx: np.ndarray, positions: np.ndarray) -> float | None:
    if not recording.obstacles or idx.size == 0:
        return None
    times = recording.times[idx]
    best = np.inf
    for o in recording.obstacles:
        if o.is_moving:
            # the shape where it was at each frame: shift the hunters instead of the shape
            c0 = np.asarray(o.centre)
            centres = np.array([obstacle_at(o, float(t), recording.bounds).centre for t in times])
            shifted = positions - (centres - c0)[:, None, :]
            d = signed_distance(from_payload(o), shifted)
        else:
            d = signed_distance(from_payload(o), positions)
        m = np.nanmin(d) if np.any(np.isfinite(d)) else np.inf
        best = min(best, float(m))
    return best if np.isfinite(best) else None


def compute_metrics(recording: Recording, scenario: Scenario) -> Metrics:
    """All the metrics of the module docstring for one run."""
    idx = np.flatnonzero(recording.hunt_mask())
    sysids = recording.sysids
    start_t = recording.hunt_start_t
    if idx.size == 0 or start_t is None:
        return Metrics(
            captured=False,
            capture_time_s=None,
            capture_began_s=None,
            hunt_start_t=start_t,
            hunt_duration_s=0.0,
            total_path_length_m=0.0,
            path_length_m={s: 0.0 for s in sysids},
            final_vertex_error_m={s: None for s in sysids},
            lower_bound_note="no frames in the hunt window",
            rms_jerk_by_vehicle_m_s3={s: None for s in sysids},
        )
    times = recording.times[idx]
    positions = recording.positions[idx]
    errors = np.linalg.norm(positions - recording.vertices[idx], axis=2)  # (H, N)
    # A hunter whose link is lost cannot hold a vertex: capture counts the live ones
    # (and needs at least one).
    live = recording.live[idx]
    counted = np.where(live, errors, 0.0)
    counted[~live.any(axis=1)] = np.nan

    a, b = _capture(times, counted, scenario.capture.radius, scenario.capture.hold_s)
    captured = b is not None
    end = b if b is not None else times.size - 1
    lengths = path_lengths(positions[: end + 1])

    final: dict[int, float | None] = {}
    for i, s in enumerate(sysids):
        ok = np.flatnonzero(np.isfinite(errors[:, i]))
        final[s] = float(errors[ok[-1], i]) if ok.size else None

    lower, exact, note, distances = _lower_bound(recording, scenario, idx)
    time_bound = (
        _capture_time_bound(recording, scenario, idx, distances) if distances is not None else None
    )
    jerks = jerk(times, positions)
    if jerks.shape[0]:
        rms_each = np.sqrt(np.mean(jerks**2, axis=0))
        rms_by: dict[int, float | None] = {s: float(rms_each[i]) for i, s in enumerate(sysids)}
        rms_all: float | None = float(np.sqrt(np.mean(jerks**2)))
    else:
        rms_by = {s: None for s in sysids}
        rms_all = None

    separation: float | None = None
    n = recording.n_vehicles
    if n > 1:
        iu = np.triu_indices(n, 1)
        diff = positions[:, iu[0], :] - positions[:, iu[1], :]
        dist = np.linalg.norm(diff, axis=2)
        if np.any(np.isfinite(dist)):
            separation = float(np.nanmin(dist))

    tracking: float | None = None
    if captured and scenario.target_moves and b is not None and b + 1 < times.size:
        after = errors[b + 1 :]
        if np.any(np.isfinite(after)):
            tracking = float(np.nanmean(after))

    return Metrics(
        captured=captured,
        capture_time_s=float(times[b] - start_t) if b is not None else None,
        capture_began_s=float(times[a] - start_t) if a is not None else None,
        hunt_start_t=float(start_t),
        hunt_duration_s=float(times[-1] - start_t),
        total_path_length_m=float(lengths.sum()),
        path_length_m={s: float(lengths[i]) for i, s in enumerate(sysids)},
        final_vertex_error_m=final,
        lower_bound_m=lower,
        lower_bound_exact=exact,
        lower_bound_note=note,
        min_separation_m=separation,
        min_obstacle_clearance_m=_clearance(recording, idx, positions),
        mean_tracking_error_m=tracking,
        capture_time_bound_s=time_bound,
        rms_jerk_m_s3=rms_all,
        rms_jerk_by_vehicle_m_s3=rms_by,
    )
