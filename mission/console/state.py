"""What the console shows, built from the backend each tick (no textual in here).

:class:`Tracker` keeps what a single look at the backend cannot tell: the path each
hunter has flown so far, the closest two airborne hunters have come, the target's and the
hunters' trails. :func:`build_view` turns one look at the backend (plus the mission, if
one is flying) into a frozen :class:`ConsoleView` that the widgets draw.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mission.backends.contract import Backend, PictureStatus, VehicleStatus
from protocol.payloads import Obstacle

TRAIL_LEN = 200
PATH_SAMPLES = 24
LOW_BATTERY = 0.2


@dataclass(frozen=True)
class VehicleRow:
    """One fleet-table row."""

    sysid: int
    link: str  # "ok" / "LOST" / "-" (never seen)
    heartbeat_age_s: float | None
    mode: str
    armed: bool
    landed: str
    position: np.ndarray | None
    speed: float | None
    battery: float | None
    vertex_distance: float | None
    downwash_s: float | None
    warnings: tuple[str, ...]
    in_air: bool


@dataclass(frozen=True)
class HuntInfo:
    phase: str
    strategy: str
    control: str
    t: float  # backend clock, s
    elapsed_s: float | None  # simulation s since the hunt began
    within: int
    hunters: int
    capture_radius: float
    hold_s: float | None  # simulation s all have been within the radius
    path_m: float
    min_separation_m: float | None
    picture: PictureStatus
    captured_in_s: float | None


@dataclass(frozen=True)
class MapData:
    lower: tuple[float, float, float]
    upper: tuple[float, float, float]
    hunters: dict[int, np.ndarray]
    trails: dict[int, np.ndarray]  # (K, 3) per sysid
    target: np.ndarray | None
    target_trail: np.ndarray  # (K, 3)
    obstacles: tuple[Obstacle, ...]
    vertices: dict[int, np.ndarray]
    paths: dict[int, np.ndarray]  # (K, 3) planned path per sysid


@dataclass(frozen=True)
class ConsoleView:
    rows: tuple[VehicleRow, ...]
    hunt: HuntInfo
    map: MapData


@dataclass
class Tracker:
    """Path so far, min separation so far (both over the hunt, as the report counts them)
    and the trails.

    With a mission flying, everything comes from its recording (every control tick, so the
    numbers do not depend on how often the screen redraws); without one, the trails come
    from the looks at the backend.
    """

    sysids: tuple[int, ...]
    path_m: float = 0.0
    min_separation_m: float | None = None
    trails: dict[int, deque] = field(default_factory=dict)
    target_trail: deque = field(default_factory=lambda: deque(maxlen=TRAIL_LEN))
    _recording: object = None
    _i: int = 0
    _prev: np.ndarray | None = None

    def _trail(self, s: int, p: np.ndarray) -> None:
        trail = self.trails.setdefault(s, deque(maxlen=TRAIL_LEN))
        if np.all(np.isfinite(p)) and (not trail or float(np.linalg.norm(trail[-1] - p)) > 0.1):
            trail.append(np.array(p, dtype=float))

    def _target(self, t: np.ndarray | None) -> None:
        if t is None or not np.all(np.isfinite(t)):
            return
        if not self.target_trail or float(np.linalg.norm(self.target_trail[-1] - t)) > 0.05:
            self.target_trail.append(np.array(t, dtype=float))

    def observe_recording(self, rec) -> None:
        """Take the frames a mission recorded since the last call."""
        if rec is not self._recording:
            self._recording, self._i, self._prev = rec, 0, None
        n = len(rec)
        if n <= self._i:
            return
        pos, phases, targets = rec.positions, rec.phases, rec.targets
        sysids = rec.sysids if hasattr(rec, "sysids") else self.sysids
        for k in range(self._i, n):
            p = pos[k]
            for j, s in enumerate(sysids):
                self._trail(s, p[j])
            self._target(targets[k])
            if phases[k] != "hunt":
                self._prev = None
                continue
            if self._prev is not None:
                self.path_m += float(np.nansum(np.linalg.norm(p - self._prev, axis=1)))
            self._prev = p
            if len(p) >= 2:
                d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
                d[np.diag_indices(len(p))] = np.inf
                m = float(np.nanmin(d))
                if self.min_separation_m is None or m < self.min_separation_m:
                    self.min_separation_m = m
        self._i = n

    def update(self, status: dict[int, VehicleStatus], target: np.ndarray | None) -> None:
        """Trails from one look at the backend (no mission flying)."""
        for s, st in status.items():
            if st.position is not None:
                self._trail(s, np.asarray(st.position, dtype=float))
        self._target(target)


def vehicle_rows(
    status: dict[int, VehicleStatus],
    vertices: dict[int, np.ndarray],
    truth: dict,
    picture_stale: bool,
) -> tuple[VehicleRow, ...]:
    rows = []
    for s in sorted(status):
        st = status[s]
        link = "-" if st.heartbeat_age_s is None else ("ok" if st.linked else "LOST")
        speed = None if st.velocity is None else float(np.linalg.norm(st.velocity))
        dist = None
        if st.position is not None and s in vertices and np.all(np.isfinite(vertices[s])):
            dist = float(np.linalg.norm(np.asarray(st.position) - vertices[s]))
        tr = truth.get(s)
        warnings = []
        if not st.linked and st.heartbeat_age_s is not None:
            warnings.append("link lost")
        if tr is not None and (tr.collided or tr.collisions > 0):
            warnings.append(f"collision x{tr.collisions}" if tr.collisions else "collision")
        if st.battery_remaining is not None and st.battery_remaining < LOW_BATTERY:
            warnings.append("battery low")
        if st.mode is not None and st.in_air and st.mode_name in ("Return", "Land") and (
            picture_stale
        ):
            warnings.append("failsafe?")
        rows.append(
            VehicleRow(
                sysid=s,
                link=link,
                heartbeat_age_s=st.heartbeat_age_s,
                mode=st.mode_name,
                armed=st.armed,
                landed=st.landed_state,
                position=st.position,
                speed=speed,
                battery=st.battery_remaining,
                vertex_distance=dist,
                downwash_s=None if tr is None else float(tr.downwash_exposure_s),
                warnings=tuple(warnings),
                in_air=st.in_air,
            )
        )
    return tuple(rows)


def planned_paths(strategy: object, now: float) -> dict[int, np.ndarray]:
    """Each hunter's remaining planned path, if the strategy exposes a plan (PSO does)."""
    plan = getattr(strategy, "plan", None)
    if plan is None or not hasattr(plan, "trajectories"):
        return {}
    out = {}
    for s, traj in zip(plan.sysids, plan.trajectories, strict=False):
        t0 = min(max(now - plan.time, 0.0), traj.duration)
        if traj.duration - t0 < 1e-6:
            continue
        ts = np.linspace(t0, traj.duration, PATH_SAMPLES)
        p, _, _ = traj.sample(ts)
        out[s] = np.asarray(p)
    return out


def _xyz(v: Sequence[float]) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def build_view(
    backend: Backend,
    tracker: Tracker,
    *,
    phase: str,
    strategy_name: str,
    control: str,
    mission=None,  # mission.hunt.HuntMission or None
    hunt_end: float | None = None,  # backend time the hunt loop ended
    flying: bool = False,  # a mission task is running
    bounds: tuple[Sequence[float], Sequence[float]],  # arena lower, upper corner (ENU)
    capture_radius: float,
) -> ConsoleView:
    status = backend.vehicle_status()
    target = backend.target()
    tpos = None if target is None else np.asarray(target.position, dtype=float)
    if mission is not None:
        tracker.observe_recording(mission.recording)
    if not flying:  # while a mission flies, its recording has every tick
        tracker.update(status, tpos)
    picture = backend.picture()
    t = backend.now()
    vertices: dict[int, np.ndarray] = {}
    paths: dict[int, np.ndarray] = {}
    elapsed = hold = captured_in = None
    within = 0
    if mission is not None:
        if tpos is not None and mission.hunt_start is not None:
            vertices = {s: tpos + off for s, off in mission.strategy.vertex_offsets().items()}
            paths = planned_paths(mission.strategy, t)
        if mission.hunt_start is not None:
            # (over MAVLink the clock read between ticks may trail the hunt's start a
            # little: the start is set a plan's computing ahead of the clock it read)
            elapsed = max((hunt_end if hunt_end is not None else t) - mission.hunt_start, 0.0)
        errs = np.nan_to_num(np.asarray(mission.errors, dtype=float), nan=np.inf)
        if mission.phase in ("hunt", "captured"):
            within = int(np.sum(errs <= capture_radius))
        mon = mission.monitor
        if mon.captured_at is not None:
            captured_in = mon.captured_at - mission.hunt_start
        elif mon.since is not None:
            hold = t - mon.since
    rows = vehicle_rows(status, vertices, backend.truth(), picture.stale)
    info = HuntInfo(
        phase=phase,
        strategy=strategy_name,
        control=control,
        t=t,
        elapsed_s=elapsed,
        within=within,
        hunters=len(status),
        capture_radius=capture_radius,
        hold_s=hold,
        path_m=tracker.path_m,
        min_separation_m=tracker.min_separation_m,
        picture=picture,
        captured_in_s=captured_in,
    )
    hunters = {r.sysid: np.asarray(r.position) for r in rows if r.position is not None}
    m = MapData(
        lower=_xyz(bounds[0]),
        upper=_xyz(bounds[1]),
        hunters=hunters,
        trails={s: np.array(tr) for s, tr in tracker.trails.items() if tr},
        target=tpos,
        target_trail=np.array(tracker.target_trail).reshape(-1, 3),
        obstacles=backend.obstacles(),
        vertices=vertices,
        paths=paths,
    )
    return ConsoleView(rows, info, m)
