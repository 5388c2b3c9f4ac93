"""The in-memory recording of a run (pure: no I/O but the CSV writer/reader).

A :class:`Recording` is built frame by frame with :meth:`Recording.append`: simulation time
``t`` (s, never decreasing), the run's ``phase`` (free text; :mod:`mission.hunt` records
``approach``, flying to the starts, and ``hunt``), hunter positions and velocities (N, 3) in the
ENU world frame, the vertex each hunter is assigned to (N, 3; NaN rows while none), each
vehicle's flight-mode name, and the target position (3,) (NaN when unknown). Rows follow
``sysids``. The arrays are exposed as read-only numpy views (no copy).

Obstacles are stored as :class:`protocol.payloads.Obstacle` (the wire/world type: it carries
an id, a velocity and the time its centre refers to), as described at ``t = 0`` by the world,
plus the arena ``bounds`` that moving obstacles bounce in; :meth:`Recording.obstacles_at`
gives them at any time with :func:`world_emulator.world.obstacle_at` (exactly what the world process
publishes). :func:`gcs.hunt.obstacles.from_payload` converts one to the planner geometry
(signed distances, shortest paths).

The hunt window: ``hunt_start_t`` is the time set by :meth:`mark_hunt_start`, else the first
frame whose phase is ``"hunt"``, else the first frame (a recording of the hunt alone);
``hunt_end_t`` the time set by :meth:`mark_hunt_end`, else the last frame. Frames before the
hunt (take-off, flying to the starts) are recorded but not counted by the metrics.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from protocol.payloads import Obstacle
from world_emulator.world import Bounds, obstacle_at

if TYPE_CHECKING:  # pragma: no cover
    from mission.scenario import Scenario

HUNT_PHASE = "hunt"
CSV_COLUMNS = (
    "time",
    "vehicle",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "vertex_x",
    "vertex_y",
    "vertex_z",
    "mode",
    "phase",
)


@dataclass(frozen=True)
class Event:
    """Something that happened at simulation time ``t`` (``kind`` e.g. ``hunt_start``)."""

    t: float
    kind: str
    detail: str = ""


def _rows3(value: ArrayLike | None, n: int, name: str) -> np.ndarray:
    if value is None:
        return np.full((n, 3), np.nan)
    a = np.asarray(value, dtype=float)
    if a.shape != (n, 3):
        raise ValueError(f"{name}: expected shape ({n}, 3), got {a.shape}")
    return a


class Recording:
    """A run, frame by frame. See the module docstring."""

    def __init__(
        self,
        sysids: Sequence[int],
        obstacles: Sequence[Obstacle] = (),
        bounds: Bounds | None = None,
        *,
        capacity: int = 1024,
    ) -> None:
        self.sysids: list[int] = [int(s) for s in sysids]
        if not self.sysids or len(set(self.sysids)) != len(self.sysids):
            raise ValueError(f"sysids must be distinct and not empty, got {list(sysids)}")
        self.obstacles: tuple[Obstacle, ...] = tuple(obstacles)
        self.bounds: Bounds = bounds if bounds is not None else Bounds()
        self.events: list[Event] = []
        self._hunt_start: float | None = None
        self._hunt_end: float | None = None
        n = len(self.sysids)
        cap = max(int(capacity), 1)
        self._n = 0
        self._t = np.empty(cap)
        self._p = np.empty((cap, n, 3))
        self._v = np.empty((cap, n, 3))
        self._vert = np.empty((cap, n, 3))
        self._target = np.empty((cap, 3))
        self._live = np.empty((cap, n), dtype=bool)
        self._phases: list[str] = []
        self._modes: list[tuple[str, ...]] = []

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, capacity: int = 1024) -> Recording:
        """An empty recording for a scenario's vehicles (sysids 1..N), obstacles and bounds."""
        world = scenario.world_description()
        return cls(scenario.sysids, world.obstacles, world.bounds, capacity=capacity)

    # -- building -------------------------------------------------------------------------

    def _grow(self) -> None:
        cap = 2 * self._t.shape[0]
        for name in ("_t", "_p", "_v", "_vert", "_target", "_live"):
            old = getattr(self, name)
            new = np.empty((cap, *old.shape[1:]), dtype=old.dtype)
            new[: self._n] = old[: self._n]
            setattr(self, name, new)

    def append(
        self,
        t: float,
        phase: str,
        positions: ArrayLike,
        velocities: ArrayLike | None = None,
        vertices: ArrayLike | None = None,
        modes: Sequence[str] | None = None,
        target: ArrayLike | None = None,
        live: ArrayLike | None = None,
    ) -> None:
        """Add one frame. ``velocities``/``vertices`` (N, 3) and ``target`` (3,) default to NaN,
        ``modes`` to empty strings, ``live`` (N,) to all True (a hunter whose link is lost
        is not live: capture does not wait for it). Raises ValueError for a wrong shape or
        a time earlier than the previous frame's."""
        n = len(self.sysids)
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"time must be finite, got {t}")
        if self._n and t < self._t[self._n - 1]:
            raise ValueError(f"time must not decrease: {t} after {self._t[self._n - 1]}")
        p = _rows3(positions, n, "positions")
        v = _rows3(velocities, n, "velocities")
        vert = _rows3(vertices, n, "vertices")
        tgt = np.full(3, np.nan) if target is None else np.asarray(target, dtype=float)
        if tgt.shape != (3,):
            raise ValueError(f"target: expected shape (3,), got {tgt.shape}")
        mode_row = ("",) * n if modes is None else tuple(str(m) for m in modes)
        if len(mode_row) != n:
            raise ValueError(f"modes: expected {n} names, got {len(mode_row)}")
        alive = np.ones(n, dtype=bool) if live is None else np.asarray(live, dtype=bool)
        if alive.shape != (n,):
            raise ValueError(f"live: expected shape ({n},), got {alive.shape}")
        if self._n == self._t.shape[0]:
            self._grow()
        i = self._n
        self._t[i] = t
        self._p[i] = p
        self._v[i] = v
        self._vert[i] = vert
        self._target[i] = tgt
        self._live[i] = alive
        self._phases.append(str(phase))
        self._modes.append(mode_row)
        self._n += 1

    def add_event(self, t: float, kind: str, detail: str = "") -> None:
        self.events.append(Event(float(t), kind, detail))

    def mark_hunt_start(self, t: float) -> None:
        self._hunt_start = float(t)
        self.add_event(t, "hunt_start")

    def mark_hunt_end(self, t: float) -> None:
        self._hunt_end = float(t)
        self.add_event(t, "hunt_end")

    # -- reading --------------------------------------------------------------------------

    def __len__(self) -> int:
        return self._n

    @property
    def n_vehicles(self) -> int:
        return len(self.sysids)

    def _view(self, a: np.ndarray) -> np.ndarray:
        out = a[: self._n]
        out.flags.writeable = False
        return out

    @property
    def times(self) -> np.ndarray:
        """(T,) simulation seconds."""
        return self._view(self._t)

    @property
    def live(self) -> np.ndarray:
        """(T, N) bool: which hunters were flying on (link up) at each frame."""
        return self._view(self._live)

    @property
    def positions(self) -> np.ndarray:
        """(T, N, 3) ENU metres."""
        return self._view(self._p)

    @property
    def velocities(self) -> np.ndarray:
        """(T, N, 3) ENU m/s."""
        return self._view(self._v)

    @property
    def vertices(self) -> np.ndarray:
        """(T, N, 3) each hunter's assigned vertex; NaN rows while none."""
        return self._view(self._vert)

    @property
    def targets(self) -> np.ndarray:
        """(T, 3) target position; NaN when unknown."""
        return self._view(self._target)

    @property
    def phases(self) -> list[str]:
        return list(self._phases)

    @property
    def modes(self) -> list[tuple[str, ...]]:
        return list(self._modes)

    @property
    def hunt_start_t(self) -> float | None:
        if self._hunt_start is not None:
            return self._hunt_start
        for t, phase in zip(self._t[: self._n], self._phases, strict=True):
            if phase == HUNT_PHASE:
                return float(t)
        return float(self._t[0]) if self._n else None

    @hunt_start_t.setter
    def hunt_start_t(self, t: float | None) -> None:
        self._hunt_start = None if t is None else float(t)

    @property
    def hunt_end_t(self) -> float | None:
        if self._hunt_end is not None:
            return self._hunt_end
        return float(self._t[self._n - 1]) if self._n else None

    @hunt_end_t.setter
    def hunt_end_t(self, t: float | None) -> None:
        self._hunt_end = None if t is None else float(t)

    def hunt_mask(self) -> np.ndarray:
        """(T,) True for the frames inside the hunt window [hunt_start_t, hunt_end_t]."""
        start, end = self.hunt_start_t, self.hunt_end_t
        t = self.times
        if start is None or end is None:
            return np.zeros(t.shape, dtype=bool)
        return (t >= start - 1e-9) & (t <= end + 1e-9)

    def obstacles_at(self, t: float) -> tuple[Obstacle, ...]:
        """The obstacles at simulation time ``t`` (moving ones bounced inside ``bounds``)."""
        return tuple(obstacle_at(o, t, self.bounds) for o in self.obstacles)


def _fmt(x: float) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.6f}"


def write_trajectories_csv(recording: Recording, path: str | Path) -> Path:
    """One row per frame and vehicle: ``time,vehicle,x,y,z,vx,vy,vz,vertex_x,vertex_y,vertex_z,
    mode,phase`` (``vehicle`` the sysid; floats with 6 decimals, ``nan`` where unknown)."""
    path = Path(path)
    t = recording.times
    data = np.concatenate([recording.positions, recording.velocities, recording.vertices], axis=2)
    modes = recording.modes
    phases = recording.phases
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for k in range(len(recording)):
            tk = _fmt(float(t[k]))
            for i, sysid in enumerate(recording.sysids):
                w.writerow(
                    [tk, sysid, *(_fmt(float(x)) for x in data[k, i]), modes[k][i], phases[k]]
                )
    return path


def read_trajectories_csv(
    path: str | Path, obstacles: Sequence[Obstacle] = (), bounds: Bounds | None = None
) -> Recording:
    """A recording back from :func:`write_trajectories_csv` (the target is not in the CSV:
    NaN). Raises ValueError for a file that is not such a CSV."""
    with Path(path).open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows or tuple(rows[0]) != CSV_COLUMNS:
        raise ValueError(f"{path}: not a trajectories CSV (header {rows[0] if rows else None})")
    body = rows[1:]
    sysids: list[int] = []
    for row in body:
        s = int(row[1])
        if s in sysids:
            break
        sysids.append(s)
    n = len(sysids)
    if n == 0 or len(body) % n:
        raise ValueError(f"{path}: rows do not form whole frames of {n} vehicles")
    rec = Recording(sysids, obstacles, bounds, capacity=len(body) // n)
    for k in range(0, len(body), n):
        frame = body[k : k + n]
        values = np.array([[float(x) for x in row[2:11]] for row in frame])
        rec.append(
            float(frame[0][0]),
            frame[0][12],
            values[:, 0:3],
            values[:, 3:6],
            values[:, 6:9],
            [row[11] for row in frame],
        )
    return rec
