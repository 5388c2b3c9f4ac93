"""Plots of a run, PNG files drawn with matplotlib's Agg canvas (no display, no pyplot state).

- ``trajectories_3d.png``: the hunters' paths in 3-D like the paper's figures (one colour
  per hunter; the hunt part solid, the flight to the start thin and dashed), hunt starts
  (circles), vertices at capture or at the end (triangles), the target's path (black),
  obstacles (cylinders as surfaces, spheres as wireframes, boxes as edges; moving ones where
  they were at the hunt start, with their track dotted); total length in the title.
- ``top_view.png``: the same seen from above, obstacles as circles / rectangles.
- ``vertex_error.png``: each hunter's distance to its vertex over hunt time, the capture
  radius, the capture time and the hold window.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3-D projection)

from mission.analysis.metrics import compute_metrics, vertex_errors
from mission.analysis.recording import Recording
from protocol.payloads import Obstacle
from world_emulator.world import obstacle_at

if TYPE_CHECKING:  # pragma: no cover
    from mission.scenario import Scenario

MAX_POINTS = 3000  # per line; longer recordings are thinned for drawing
DPI = 110


def _colours(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


def _stride(n: int) -> int:
    return max(1, int(np.ceil(n / MAX_POINTS)))


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=DPI)
    return path


def _finish(
    fig: Figure,
    ax: Any,
    labels: tuple[str, str],
    scenario: Scenario,
    report: Mapping[str, Any],
    legend_loc: str,
    path: str | Path,
) -> Path:
    """Axis labels, the run's title, the legend; lay out and write the PNG."""
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(_title(scenario, report), fontsize=10)
    ax.legend(loc=legend_loc, fontsize=8)
    fig.tight_layout()
    return _save(fig, Path(path))


def _title(scenario: Scenario, report: Mapping[str, Any]) -> str:
    parts = [f"{scenario.name} ({report.get('strategy', scenario.strategy.name)})"]
    total = report.get("total_path_length_m")
    if total is not None:
        parts.append(f"total length {total:.2f} m")
    bound = report.get("lower_bound_m")
    if bound is not None:
        parts.append(f"bound {bound:.2f} m")
    if report.get("captured"):
        ct = report.get("capture_time_s")
        parts.append(f"captured at {ct:.1f} s" if ct is not None else "captured")
    else:
        parts.append("not captured")
    return ", ".join(parts)


class _Frames:
    """The pieces of a recording the plots need, computed once."""

    def __init__(self, recording: Recording) -> None:
        self.rec = recording
        self.mask = recording.hunt_mask()
        idx = np.flatnonzero(self.mask)
        self.hunt_idx = idx
        self.pre_idx = np.flatnonzero(
            ~self.mask
            & (
                recording.times
                < (recording.hunt_start_t if recording.hunt_start_t is not None else np.inf)
            )
        )
        self.t0 = recording.hunt_start_t if recording.hunt_start_t is not None else 0.0

    def hunt(self, a: np.ndarray) -> np.ndarray:
        return a[self.hunt_idx][:: _stride(self.hunt_idx.size)]

    def pre(self, a: np.ndarray) -> np.ndarray:
        return a[self.pre_idx][:: _stride(self.pre_idx.size)]

    def start_positions(self) -> np.ndarray:
        if self.hunt_idx.size == 0:
            return np.full((self.rec.n_vehicles, 3), np.nan)
        return self.rec.positions[self.hunt_idx[0]]

    def final_vertices(self, capture_time_s: float | None) -> np.ndarray:
        """Each hunter's vertex at the capture frame, else its last known one."""
        verts = self.rec.vertices[self.hunt_idx] if self.hunt_idx.size else self.rec.vertices
        out = np.full((self.rec.n_vehicles, 3), np.nan)
        if verts.shape[0] == 0:
            return out
        if capture_time_s is not None:
            t = self.rec.times[self.hunt_idx] - self.t0
            k = int(np.argmin(np.abs(t - capture_time_s)))
            verts = verts[: k + 1]
        for i in range(self.rec.n_vehicles):
            ok = np.flatnonzero(np.all(np.isfinite(verts[:, i]), axis=1))
            if ok.size:
                out[i] = verts[ok[-1], i]
        return out


def _obstacle_tracks(frames: _Frames) -> list[tuple[Obstacle, np.ndarray | None]]:
    """Each obstacle at the hunt start, and for a moving one its reference-point track."""
    rec = frames.rec
    out: list[tuple[Obstacle, np.ndarray | None]] = []
    at_start = rec.obstacles_at(frames.t0)
    times = rec.times[frames.hunt_idx][:: max(1, _stride(frames.hunt_idx.size) * 4)]
    for original, o in zip(rec.obstacles, at_start, strict=True):
        track = None
        if original.is_moving and times.size > 1:
            track = np.array(
                [obstacle_at(original, float(t), rec.bounds).aabb_centre for t in times]
            )
        out.append((o, track))
    return out


def _draw_obstacle_3d(ax: Any, o: Obstacle) -> None:
    style = dict(color="0.45", alpha=0.35, linewidth=0.4)
    if o.kind == "cylinder":
        th = np.linspace(0.0, 2.0 * np.pi, 32)
        z = np.array([o.centre[2], o.centre[2] + o.height])
        tt, zz = np.meshgrid(th, z)
        ax.plot_surface(
            o.centre[0] + o.radius * np.cos(tt),
            o.centre[1] + o.radius * np.sin(tt),
            zz,
            color="0.55",
            alpha=0.35,
            linewidth=0,
            shade=False,
        )
        for zc in z:
            ax.plot(
                o.centre[0] + o.radius * np.cos(th),
                o.centre[1] + o.radius * np.sin(th),
                np.full_like(th, zc),
                **style,
            )
    elif o.kind == "sphere":
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, np.pi, 9))
        ax.plot_wireframe(
            o.centre[0] + o.radius * np.cos(u) * np.sin(v),
            o.centre[1] + o.radius * np.sin(u) * np.sin(v),
            o.centre[2] + o.radius * np.cos(v),
            **style,
        )
    else:
        c, h = np.asarray(o.centre), np.asarray(o.half_extents)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        pts = c + corners * h
        for i in range(8):
            for j in range(i + 1, 8):
                if np.sum(corners[i] != corners[j]) == 1:
                    ax.plot(*pts[[i, j]].T, color="0.35", linewidth=0.8)


def _set_equal_3d(ax: Any, points: np.ndarray) -> None:
    pts = points[np.all(np.isfinite(points), axis=1)]
    if pts.size == 0:
        return
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.maximum(hi - lo, 1.0)
    mid = (lo + hi) / 2.0
    lo, hi = mid - span / 2 - 0.5, mid + span / 2 + 0.5
    lo[2] = min(lo[2], 0.0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))


def plot_trajectories_3d(
    recording: Recording,
    scenario: Scenario,
    report: Mapping[str, Any],
    path: str | Path,
    *,
    _frames: _Frames | None = None,
) -> Path:
    frames = _frames or _Frames(recording)
    fig = Figure(figsize=(8.0, 7.0))
    ax = fig.add_subplot(projection="3d")
    colours = _colours(recording.n_vehicles)
    hunt_p = frames.hunt(recording.positions)
    pre_p = frames.pre(recording.positions)
    starts = frames.start_positions()
    verts = frames.final_vertices(report.get("capture_time_s"))
    extent = [hunt_p.reshape(-1, 3), starts, verts]
    for i, sysid in enumerate(recording.sysids):
        c = colours[i]
        if pre_p.shape[0] > 1:
            ax.plot(*pre_p[:, i].T, color=c, linewidth=0.7, linestyle="--", alpha=0.5)
        ax.plot(*hunt_p[:, i].T, color=c, linewidth=1.6, label=f"hunter {sysid}")
        ax.scatter(*starts[i], color=c, marker="o", s=36, edgecolors="k", linewidths=0.5)
        ax.scatter(*verts[i], color=c, marker="^", s=60, edgecolors="k", linewidths=0.5)
    tgt = frames.hunt(recording.targets)
    tgt = tgt[np.all(np.isfinite(tgt), axis=1)]
    if tgt.shape[0]:
        ax.plot(*tgt.T, color="k", linewidth=1.2, label="target")
        ax.scatter(*tgt[-1], color="k", marker="*", s=110)
        extent.append(tgt)
    for o, track in _obstacle_tracks(frames):
        _draw_obstacle_3d(ax, o)
        if track is not None:
            ax.plot(*track.T, color="0.4", linestyle=":", linewidth=1.0)
        extent.append(np.array([o.aabb_centre]))
    _set_equal_3d(ax, np.vstack(extent))
    ax.set_zlabel("z up (m)")
    return _finish(fig, ax, ("x east (m)", "y north (m)"), scenario, report, "upper left", path)


def plot_top_view(
    recording: Recording,
    scenario: Scenario,
    report: Mapping[str, Any],
    path: str | Path,
    *,
    _frames: _Frames | None = None,
) -> Path:
    frames = _frames or _Frames(recording)
    fig = Figure(figsize=(7.0, 7.0))
    ax = fig.add_subplot()
    draw_top_view(ax, recording, report, _frames=frames)
    return _finish(fig, ax, ("x east (m)", "y north (m)"), scenario, report, "best", path)


def draw_top_view(
    ax: Any,
    recording: Recording,
    report: Mapping[str, Any],
    *,
    target: np.ndarray | None = None,
    _frames: _Frames | None = None,
) -> None:
    """The top view's lines and patches onto ``ax`` (no labels or title). ``target``: the
    target's track (T, 2+) to draw instead of the recorded one (e.g. for a recording read
    back from CSV, which has no target)."""
    frames = _frames or _Frames(recording)
    colours = _colours(recording.n_vehicles)
    hunt_p = frames.hunt(recording.positions)
    pre_p = frames.pre(recording.positions)
    starts = frames.start_positions()
    verts = frames.final_vertices(report.get("capture_time_s"))
    for i, sysid in enumerate(recording.sysids):
        c = colours[i]
        if pre_p.shape[0] > 1:
            ax.plot(pre_p[:, i, 0], pre_p[:, i, 1], color=c, lw=0.7, ls="--", alpha=0.5)
        ax.plot(hunt_p[:, i, 0], hunt_p[:, i, 1], color=c, lw=1.6, label=f"hunter {sysid}")
        ax.plot(starts[i, 0], starts[i, 1], "o", color=c, mec="k", mew=0.5)
        ax.plot(verts[i, 0], verts[i, 1], "^", color=c, mec="k", mew=0.5, ms=8)
    tgt = frames.hunt(recording.targets) if target is None else np.asarray(target, float)
    tgt = tgt[np.all(np.isfinite(tgt), axis=1)]
    if tgt.shape[0]:
        ax.plot(tgt[:, 0], tgt[:, 1], color="k", lw=1.2, label="target")
        ax.plot(tgt[-1, 0], tgt[-1, 1], "*", color="k", ms=12)
    for o, track in _obstacle_tracks(frames):
        patch: Rectangle | Circle
        if o.kind == "box":
            patch = Rectangle(
                (o.centre[0] - o.half_extents[0], o.centre[1] - o.half_extents[1]),
                2 * o.half_extents[0],
                2 * o.half_extents[1],
            )
        else:
            patch = Circle((o.centre[0], o.centre[1]), o.radius)
        patch.set(facecolor="0.6", edgecolor="0.2", alpha=0.5)
        ax.add_patch(patch)
        ax.annotate(o.id, (o.centre[0], o.centre[1]), fontsize=7, ha="center", va="center")
        if track is not None:
            ax.plot(track[:, 0], track[:, 1], color="0.4", ls=":", lw=1.0)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def plot_vertex_error(
    recording: Recording,
    scenario: Scenario,
    report: Mapping[str, Any],
    path: str | Path,
    *,
    _frames: _Frames | None = None,
) -> Path:
    frames = _frames or _Frames(recording)
    fig = Figure(figsize=(8.0, 4.5))
    ax = fig.add_subplot()
    colours = _colours(recording.n_vehicles)
    t = frames.hunt(recording.times) - frames.t0
    err = frames.hunt(vertex_errors(recording))
    for i, sysid in enumerate(recording.sysids):
        ax.plot(t, err[:, i], color=colours[i], lw=1.3, label=f"hunter {sysid}")
    ax.axhline(
        scenario.capture.radius,
        color="k",
        ls="--",
        lw=0.9,
        label=f"capture radius {scenario.capture.radius:g} m",
    )
    capture = report.get("capture_time_s")
    if capture is not None:
        began = compute_metrics(recording, scenario).capture_began_s
        if began is not None:
            ax.axvspan(began, capture, color="0.5", alpha=0.2, label="hold")
        ax.axvline(capture, color="k", lw=1.2, label=f"captured {capture:.1f} s")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    labels = ("hunt time (s)", "distance to vertex (m)")
    return _finish(fig, ax, labels, scenario, report, "upper right", path)


def plot_all(
    recording: Recording, scenario: Scenario, report: Mapping[str, Any], out_dir: str | Path
) -> list[Path]:
    """Write trajectories_3d.png, top_view.png and vertex_error.png into ``out_dir``
    (created if needed); return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    frames = _Frames(recording)
    return [
        plot_trajectories_3d(
            recording, scenario, report, out / "trajectories_3d.png", _frames=frames
        ),
        plot_top_view(recording, scenario, report, out / "top_view.png", _frames=frames),
        plot_vertex_error(recording, scenario, report, out / "vertex_error.png", _frames=frames),
    ]
