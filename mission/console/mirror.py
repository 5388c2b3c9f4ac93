"""The console's view on zenoh and back (no textual in here).

A ground station publishes what its console shows (or would show, for ``uav-hunt run``) with
:class:`gcs.publication.StatePublisher`, which the MAVLink backend opens on its zenoh session
(``backend.state_publisher``; in-process runs have no zenoh session and publish nothing).

- :func:`payloads_from_view` turns a :class:`~mission.console.state.ConsoleView` into the
  payloads of :mod:`protocol.gcs_state`; :func:`view_from_payloads` turns them back into a
  view the console's widgets draw (``uav-hunt console --attach``).
- :func:`mirror_view` / :func:`mirror_line` are the console's hooks (its view each redraw,
  each event-log line); :class:`RunMirror` does the same for ``uav-hunt run``, as a task
  beside the hunt (status at 5 Hz, a phase change at once), out of the control loop.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from gcs.publication import EventLine, StatePublisher
from mission.backends.contract import Backend, PictureStatus
from mission.console.state import (
    TRAIL_LEN,
    ConsoleView,
    HuntInfo,
    MapData,
    Tracker,
    VehicleRow,
    build_view,
)
from protocol.gcs_state import (
    PHASES,
    FleetStatus,
    GcsPlan,
    GcsStatus,
    VehicleStatus,
)
from protocol.payloads import PayloadError

log = logging.getLogger(__name__)

MIRROR_PERIOD_S = 0.2  # wall s between looks of a run's mirror (the publisher's rate, 5 Hz)
DEFAULT_BOUNDS = ((-10.0, -10.0, 0.0), (10.0, 10.0, 10.0))  # until a plan arrives


# ---- console styles <-> event levels ----------------------------------------------------------
def style_level(style: str) -> str:
    """The event level of a console log line's rich style."""
    if "red" in style:
        return "error"
    if "yellow" in style:
        return "warning"
    if "cyan" in style:
        return "phase"
    if "green" in style:
        return "ok"
    return "info"


LEVEL_STYLE = {"error": "red", "warning": "yellow", "phase": "bold cyan", "ok": "green",
               "info": ""}


# ---- view -> payloads ---------------------------------------------------------------------------
def _vec(a: Any) -> tuple[float, float, float] | None:
    if a is None:
        return None
    v = np.asarray(a, dtype=float).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        return None
    return (float(v[0]), float(v[1]), float(v[2]))


def _nonneg(x: float | None) -> float | None:
    return None if x is None or not np.isfinite(x) else max(float(x), 0.0)


def payloads_from_view(
    view: ConsoleView, *, scenario: str = "", arena: str = ""
) -> tuple[GcsStatus, FleetStatus, GcsPlan]:
    """The status, vehicles and plan payloads of one console view (PayloadError if the
    view holds something a payload cannot carry)."""
    h, m = view.hunt, view.map
    t = max(float(h.t), 0.0)
    status = GcsStatus(
        t=t,
        phase=h.phase if h.phase in PHASES else "idle",
        strategy=h.strategy,
        control=h.control,
        scenario=scenario,
        arena=arena,
        elapsed_s=_nonneg(h.elapsed_s),
        within=h.within,
        hunters=h.hunters,
        capture_radius=h.capture_radius,
        hold_s=_nonneg(h.hold_s),
        captured_in_s=_nonneg(h.captured_in_s),
        path_m=max(float(h.path_m), 0.0),
        min_separation_m=_nonneg(h.min_separation_m),
        picture_age_s=_nonneg(h.picture.age_s),
        picture_stale=bool(h.picture.stale),
        picture_reason=h.picture.reason[:400],
        target=_vec(m.target),
    )
    rows = []
    for r in view.rows:
        battery = r.battery
        if battery is not None:
            battery = min(max(float(battery), 0.0), 1.0) if np.isfinite(battery) else None
        rows.append(VehicleStatus(
            sysid=r.sysid,
            linked=r.link == "ok",
            heartbeat_age_s=_nonneg(r.heartbeat_age_s),
            mode=r.mode or "-",
            armed=bool(r.armed),
            landed=r.landed or "undefined",
            position=_vec(r.position),
            velocity=None,  # the row keeps the speed only: the watcher shows the same
            battery=battery,
            vertex=_vec(m.vertices.get(r.sysid)),
            vertex_distance=_nonneg(r.vertex_distance),
            downwash_s=_nonneg(r.downwash_s),
            warnings=tuple(r.warnings),
            in_air=bool(r.in_air),
            speed=_nonneg(r.speed),
        ))
    fleet = FleetStatus(t, tuple(rows))
    vertices = {s: v for s, a in m.vertices.items() if (v := _vec(a)) is not None}
    paths = {}
    for s, pts in m.paths.items():
        p = np.asarray(pts, dtype=float).reshape(-1, 3)
        p = p[np.all(np.isfinite(p), axis=1)]
        if len(p):
            paths[s] = tuple((float(x), float(y), float(z)) for x, y, z in p)
    plan = GcsPlan(t, m.lower, m.upper, tuple(m.obstacles), vertices, paths)
    return status, fleet, plan


# ---- payloads -> view ---------------------------------------------------------------------------
class Trails:
    """What a watcher draws as trails: each vehicle's and the target's past positions."""

    def __init__(self) -> None:
        self.hunters: dict[int, deque[np.ndarray]] = {}
        self.target: deque[np.ndarray] = deque(maxlen=TRAIL_LEN)

    @staticmethod
    def _add(trail: deque[np.ndarray], p: Sequence[float], step: float) -> None:
        a = np.asarray(p, dtype=float)
        if not trail or float(np.linalg.norm(trail[-1] - a)) > step:
            trail.append(a)

    def update(self, status: GcsStatus | None, fleet: FleetStatus | None) -> None:
        if fleet is not None:
            for r in fleet.vehicles:
                if r.position is not None:
                    self._add(self.hunters.setdefault(r.sysid, deque(maxlen=TRAIL_LEN)),
                              r.position, 0.1)
        if status is not None and status.target is not None:
            self._add(self.target, status.target, 0.05)


def view_from_payloads(
    status: GcsStatus, fleet: FleetStatus, plan: GcsPlan | None, trails: Trails | None = None
) -> ConsoleView:
    """A console view of what a ground station published (the watcher's widgets draw it)."""
    rows = tuple(
        VehicleRow(
            sysid=r.sysid,
            link="-" if r.heartbeat_age_s is None else ("ok" if r.linked else "LOST"),
            heartbeat_age_s=r.heartbeat_age_s,
            mode=r.mode,
            armed=r.armed,
            landed=r.landed,
            position=None if r.position is None else np.array(r.position),
            speed=r.speed if r.speed is not None else (
                None if r.velocity is None else float(np.linalg.norm(r.velocity))),
            battery=r.battery,
            vertex_distance=r.vertex_distance,
            downwash_s=r.downwash_s,
            warnings=r.warnings,
            in_air=r.in_air,
        )
        for r in fleet.vehicles
    )
    info = HuntInfo(
        phase=status.phase,
        strategy=status.strategy,
        control=status.control,
        t=status.t,
        elapsed_s=status.elapsed_s,
        within=status.within,
        hunters=status.hunters,
        capture_radius=status.capture_radius,
        hold_s=status.hold_s,
        path_m=status.path_m,
        min_separation_m=status.min_separation_m,
        picture=PictureStatus(status.picture_age_s, status.picture_stale,
                              status.picture_reason),
        captured_in_s=status.captured_in_s,
    )
    lower, upper = (plan.lower, plan.upper) if plan is not None else DEFAULT_BOUNDS
    trails = trails or Trails()
    m = MapData(
        lower=lower,
        upper=upper,
        hunters={r.sysid: r.position for r in rows if r.position is not None},
        trails={s: np.array(tr) for s, tr in trails.hunters.items() if tr},
        target=None if status.target is None else np.array(status.target),
        target_trail=np.array(trails.target).reshape(-1, 3),
        obstacles=plan.obstacles if plan is not None else (),
        vertices={} if plan is None else {s: np.array(v) for s, v in plan.vertices.items()},
        paths={} if plan is None else {s: np.array(p).reshape(-1, 3)
                                       for s, p in plan.paths.items()},
    )
    return ConsoleView(rows, info, m)


# ---- the publishing side ------------------------------------------------------------------------
def publisher_of(backend: object) -> StatePublisher | None:
    """The backend's state publisher (MAVLink backends have one; in-process none)."""
    pub = getattr(backend, "state_publisher", None) if backend is not None else None
    return pub if isinstance(pub, StatePublisher) and not pub.closed else None


def mirror_view(backend: object, view: ConsoleView, scenario: str = "", arena: str = "",
                *, force: bool = False) -> None:
    """Publish a console view if it is due (or its phase changed); never raises."""
    pub = publisher_of(backend)
    if pub is None or not (force or pub.due() or pub.phase != view.hunt.phase):
        return
    try:
        status, fleet, plan = payloads_from_view(view, scenario=scenario, arena=arena)
    except (PayloadError, ValueError, TypeError) as e:
        log.debug("GCS state not published: %s", e)
        return
    pub.publish(status, fleet, plan)


def mirror_line(backend: object, text: str, style: str = "") -> None:
    """Publish one event-log line (the console's ``say``); never raises."""
    pub = publisher_of(backend)
    if pub is None:
        return
    # stamped with the clock of the last status sent: the backend's clock is not read here
    # (the console may say a line on another thread than the backend's)
    pub.event(pub.t, text, style_level(style))


class RunMirror:
    """``uav-hunt run``'s ground station state on zenoh: a task that looks at the mission
    every MIRROR_PERIOD_S (wall) and publishes the view a console would show, phase changes
    and faults as events; the run's vehicle events too (a run has no console to take them)."""

    def __init__(self, backend: Backend, publisher: StatePublisher, scenario: Any,
                 control: str) -> None:
        self.backend = backend
        self.publisher = publisher
        self.scenario = scenario
        self.control = control
        self.tracker = Tracker(tuple(scenario.sysids))
        self.mission: Any = None  # mission.hunt.HuntMission, once made
        self._phase = "idle"
        self._faults = 0
        self._task: asyncio.Task[None] | None = None

    def start(self) -> None:
        self._task = asyncio.create_task(self._loop(), name="gcs-state-mirror")

    async def _loop(self) -> None:
        while True:
            try:
                self.look()
            except Exception:  # noqa: BLE001 - a watcher's view never stops the run
                log.debug("GCS state mirror failed", exc_info=True)
            await asyncio.sleep(MIRROR_PERIOD_S)

    def progress(self, phase: str) -> None:
        """The hunt's progress callback: a phase change goes out at once (``captured`` may
        last a single control tick before landing)."""
        if phase != self._phase:
            self.look()

    def look(self) -> None:
        m, b = self.mission, self.backend
        if m is None:
            return
        events: list[EventLine] = []
        if m.phase != self._phase:
            events.append((b.now(), f"{b.now():7.2f}  phase {self._phase} -> {m.phase}",
                           "phase"))
            self._phase = m.phase
        for f in m.faults[self._faults:]:
            who = f" v{f.sysid}" if f.sysid is not None else ""
            level = "ok" if f.what in ("link_back", "picture_back") else "warning"
            events.append((f.t, f"{f.t:7.2f} {who}  {f.what}: {f.detail}", level))
        self._faults = len(m.faults)
        for e in b.take_events():
            level = "error" if e.kind == "link_lost" else "ok" if e.kind == "link_back" else \
                "info"
            events.append((e.t, f"{e.t:7.2f}  v{e.sysid}  {e.text}", level))
        force = bool(events) and any(lv == "phase" for _, _, lv in events)
        if events:
            self.publisher.publish(events=events)
        if not (force or self.publisher.due()):
            return
        b_ = self.scenario.arena.bounds
        hunting = m.phase in ("hunt", "captured")
        view = build_view(
            b,
            self.tracker,
            phase=m.phase,
            strategy_name=self.scenario.strategy.name,
            control=self.control,
            mission=m,
            hunt_end=None if hunting or m.hunt_start is None else m.recording.hunt_end_t,
            flying=True,
            bounds=(tuple(b_.lower), tuple(b_.upper)),
            capture_radius=self.scenario.capture.radius,
        )
        mirror_view(b, view, self.scenario.name, self.scenario.arena.name, force=force)

    async def stop(self) -> None:
        """The last state (``landed``, or where an abort left it), then no more."""
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._task
        with contextlib.suppress(Exception):
            self.look()


__all__ = ["LEVEL_STYLE", "RunMirror", "Trails", "mirror_line", "mirror_view",
           "payloads_from_view", "publisher_of", "style_level", "view_from_payloads"]
