"""A scripted hunt, backend-agnostic: take off, fly to the starts, hunt, land.

The same script flies the SITL processes over MAVLink and zenoh and the
in-process models; only the backend differs. Approach and landing are
recorded but not counted in the metrics (the hunt window is marked).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gcs.hunt.strategy import Strategy
from gcs.hunt_controller import ControlMode, HuntController, PositionCommand, hunt_obstacles
from mission.recording import Recording
from mission.scenario import Scenario
from mission.strategies import make_strategy

log = logging.getLogger(__name__)

POSITION_RATE_HZ = 20.0
ATTITUDE_RATE_HZ = 50.0
TAKEOFF_ALTITUDE_M = 2.0
START_TOLERANCE_M = 0.15
START_SPEED_MPS = 0.2
OFFBOARD_WARMUP_S = 1.5
APPROACH_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class Progress:
    phase: str
    t: float  # simulation s since the phase began
    errors: np.ndarray  # (N,) distance of each hunter to its goal (start or vertex)


@dataclass
class FlightResult:
    recording: Recording
    captured: bool
    capture_time_s: float | None
    wall_time_s: float


class CaptureMonitor:
    """Online capture: all within radius of their vertices for hold_s (as mission.metrics)."""

    def __init__(self, radius: float, hold_s: float) -> None:
        self.radius, self.hold_s = radius, hold_s
        self.since: float | None = None
        self.captured_at: float | None = None

    def update(self, t: float, errors: np.ndarray) -> bool:
        if self.captured_at is not None:
            return True
        within = errors.size > 0 and bool(np.all(np.nan_to_num(errors, nan=np.inf) <= self.radius))
        if not within:
            self.since = None
            return False
        if self.since is None:
            self.since = t
        if t - self.since >= self.hold_s - 1e-9:
            self.captured_at = t
            return True
        return False


async def fly_hunt(
    scenario: Scenario,
    backend,
    *,
    control: ControlMode | None = None,
    on_progress: Callable[[Progress], None] | None = None,
    strategy: Strategy | None = None,
) -> FlightResult:
    """Fly the scenario on the backend; ``strategy`` defaults to the scenario's."""
    wall0 = time.monotonic()
    control = control or scenario.control.mode  # type: ignore[assignment]
    rec = Recording.from_scenario(scenario, capacity=4096)
    starts = np.asarray(scenario.vehicles.starts, dtype=float)
    sysids = list(scenario.sysids)

    def snapshot():
        hunters = backend.hunters()
        p = np.array([h.position for h in hunters])
        v = np.array([h.velocity for h in hunters])
        return hunters, p, v

    def modes() -> list[str]:
        m = backend.modes()
        return [m.get(s, "") for s in sysids]

    # 1. take off
    log.info("phase takeoff: %d vehicles to %.1f m", len(sysids), TAKEOFF_ALTITUDE_M)
    await backend.takeoff_all(TAKEOFF_ALTITUDE_M)

    # 2. fly to the start points (offboard position), not counted in the metrics
    start_cmds = {
        s: PositionCommand(starts[i], np.zeros(3), np.zeros(3), None) for i, s in enumerate(sysids)
    }
    t_phase = backend.now()
    offboard = False
    dt = 1.0 / POSITION_RATE_HZ
    while True:
        backend.check()
        backend.command(start_cmds)
        t = backend.now()
        _, p, v = snapshot()
        rec.append(t, "approach", p, v, starts, modes(), _target_position(backend))
        err = np.linalg.norm(p - starts, axis=1)
        if on_progress:
            on_progress(Progress("approach", t - t_phase, err))
        if not offboard and t - t_phase >= OFFBOARD_WARMUP_S:
            await backend.start_offboard_all()
            offboard = True
        if (
            offboard
            and np.all(err < START_TOLERANCE_M)
            and np.all(np.linalg.norm(v, axis=1) < START_SPEED_MPS)
        ):
            break
        if t - t_phase > APPROACH_TIMEOUT_S:
            raise TimeoutError(
                f"hunters did not reach their start points within {APPROACH_TIMEOUT_S:.0f} s "
                f"(errors {np.round(err, 2).tolist()} m)"
            )
        await backend.advance(dt)
    await backend.advance(dt)  # the hunt's first frame comes one tick after the last approach one

    # 3. hunt
    strategy = strategy if strategy is not None else make_strategy(scenario)
    controller = HuntController(strategy, control)
    controller.reset()
    dt = 1.0 / (POSITION_RATE_HZ if control == "position" else ATTITUDE_RATE_HZ)
    monitor = CaptureMonitor(scenario.capture.radius, scenario.capture.hold_s)
    t0 = backend.now()
    t_prev = t0 - dt
    rec.mark_hunt_start(t0)
    log.info("phase hunt: strategy %s, control %s", scenario.strategy.name, control)
    while True:
        backend.check()
        t = backend.now()
        hunters, p, v = snapshot()
        target = backend.target()
        if target is None:
            log.warning("no fresh target in the picture: hunters hold")
            await backend.advance(dt)
            if t - t0 > scenario.time_limit_s:
                break
            continue
        obstacles = hunt_obstacles(backend.obstacles())
        # The controller integrates over the time that really passed (a busy GCS ticks late).
        step = min(max(t - t_prev, 1e-3), 0.2)
        t_prev = t
        cmds = controller.tick(t, step, hunters, target, obstacles, backend.linked())
        backend.command(cmds)
        offsets = strategy.vertex_offsets()
        vertices = np.array([target.position + offsets.get(s, np.full(3, np.nan)) for s in sysids])
        rec.append(t, "hunt", p, v, vertices, modes(), target.position)
        err = np.linalg.norm(p - vertices, axis=1)
        newly = monitor.captured_at is None and monitor.update(t, err)
        if newly:
            rec.add_event(t, "captured")
            log.info("captured at %.2f s", t - t0)
        if on_progress:
            on_progress(Progress("hunt", t - t0, err))
        if monitor.captured_at is not None and not scenario.target_moves:
            break
        if t - t0 >= scenario.time_limit_s:
            break
        await backend.advance(dt)
    rec.mark_hunt_end(backend.now())

    # 4. land
    log.info("phase land")
    await backend.land_all()
    captured = monitor.captured_at is not None
    return FlightResult(
        recording=rec,
        captured=captured,
        capture_time_s=(monitor.captured_at - t0) if captured else None,
        wall_time_s=time.monotonic() - wall0,
    )


def _target_position(backend) -> np.ndarray | None:
    t = backend.target()
    return None if t is None else t.position
