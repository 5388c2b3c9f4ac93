"""The paper's method as a :class:`~gcs.hunt.strategy.Strategy` (Fig. 3 flow chart).

A full re-plan (re-assign + PSO + time-parameterise) happens when there is no plan, the
hunters changed, the obstacles' shapes changed, or the replan period elapsed. It:

1. places the formation on the target and re-assigns vertices with the
   cosine cost and hysteresis (:func:`gcs.hunt.allocation.reassign`: switch
   only for a clear gain, never for a hunter already locked on its vertex);
2. keeps the trajectory of every hunter that keeps its vertex while that trajectory is
   still good (below); a hunter within ``lock_radius`` of its vertex gets none (it tracks);
3. plans PSO paths for the others from their current positions and time-parameterises
   them, starting at the hunter's current speed along the path.

Between full re-plans only the hunters whose trajectory went bad are re-planned (every
``replan_interval`` at most). A trajectory goes bad when

- **the target's prediction moved**: the strategy assumes the target keeps its current
  velocity (``TargetState.velocity``; exact for a straight line, within centimetres for
  the figures' slow circle over a few seconds; an evasive target is not predictable and
  is simply re-planned against as its prediction moves). Each path ends where the vertex
  will be when the hunter arrives (intercept: the arrival time from the flight time over
  the straight line, refined, then the path's end moved to where the vertex will be at
  the trajectory's real duration). A trajectory is re-planned when the vertex's predicted
  position at its arrival moved more than ``replan_distance`` from its end;
- **it meets a moving obstacle**: each obstacle's velocity is estimated from its centre
  over the last ~0.5 s of pictures; the rest of the trajectory, and 1 s at its end, is
  checked in space-time against every obstacle moved at that velocity (vehicle radius
  plus half the planner's margin: hysteresis against the full margin the plan used). A
  moving obstacle alone (the world moved, the plan is still clear) re-plans nothing.
  When planning, PSO avoids each moving obstacle's swept volume over the expected flight
  time (copies along its predicted track); where that closes the way, it plans around
  the obstacles as they are and the space-time check re-plans later if needed.

Each step returns the trajectory sample at ``t - plan_time``; once a
hunter's trajectory is finished it tracks its live vertex (target position
plus offset) with the target velocity as feed-forward, which follows a
moving target without replanning. The avoidance acceleration
(:func:`gcs.hunt.avoidance.avoidance_accel`, from the measured states) is
added to the acceleration feed-forward, plus a small position nudge
``nudge_gain * u`` (at most ``nudge_max``) so a position controller does not
cancel it. Yaw points at the target.

Pure apart from the ``numpy.random.Generator`` it owns (seeded in the
constructor, restarted by :meth:`PSOStrategy.reset`) and its current plan.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from gcs.hunt.allocation import CostName, reassign
from gcs.hunt.avoidance import AvoidanceParams, avoidance_accel
from gcs.hunt.controller import VehicleFeedForward
from gcs.hunt.formation import Formation
from gcs.hunt.obstacle_guard import GuardParams, guard_setpoints
from gcs.hunt.obstacles import Box, Cylinder, Obstacle, inflated, penetration
from gcs.hunt.pso import PlannedPath, PSOParams, plan_paths
from gcs.hunt.strategy import HunterState, Setpoint, TargetState
from gcs.hunt.trajectory import (
    Trajectory,
    TrajectoryLimits,
    time_parameterise,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PSOStrategyConfig:
    """Settings of :class:`PSOStrategy` (distances m, times s)."""

    formation: Formation = field(default_factory=Formation)
    assignment_cost: CostName = "cosine"
    switch_margin_rel: float = field(default=0.1, metadata={"ge": 0.0})
    switch_margin_abs: float = field(default=0.05, metadata={"ge": 0.0})
    lock_radius: float = field(default=0.3, metadata={"ge": 0.0})
    replan_distance: float = field(default=0.5, metadata={"ge": 0.0})
    replan_period: float | None = field(default=5.0, metadata={"gt": 0.0})
    # The planning step (the paper's dt): after a plan, a changed picture (target moved,
    # obstacles moved) is looked at again only this much later; no plan yet or other
    # hunters replan at once. A scenario sets it from limits.dt; 0 looks at every step.
    replan_interval: float = field(default=0.0, metadata={"ge": 0.0})
    pso: PSOParams = field(default_factory=PSOParams)
    limits: TrajectoryLimits = field(default_factory=TrajectoryLimits)
    avoidance: AvoidanceParams | None = field(default_factory=AvoidanceParams)
    nudge_gain: float = field(default=0.05, metadata={"ge": 0.0})  # s^2
    nudge_max: float = field(default=0.3, metadata={"ge": 0.0})
    arena: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    guard: GuardParams | None = field(default_factory=GuardParams)
    # Tracking (module docstring): the S-curve time law's jerk window (jerk_time_s),
    # how far ahead the acceleration feed-forward is sampled (the vehicle's tilt lag), and
    # the vehicle model the controller turns it into commands with (None: as planned).
    # 0.7 s (was 0.3): on Figs. 4-7 in-process every figure flew shorter (length / bound
    # 1.011 / 1.023 / 1.037 / 1.031 -> 0.983 / 1.018 / 1.034 / 1.026 in position control,
    # 1.024 / 1.028 / 1.045 / 1.030 -> 1.021 / 1.022 / 1.038 / 1.026 in attitude control) and
    # 12-30 % smoother (RMS jerk), for 0.2 s more to capture on Figs. 5-7 (0.3 s less on 4)
    jerk_time_s: float = field(default=0.7, metadata={"ge": 0.0})
    # The horizontal lead: 0.12 s (was 0.1) flew in-process Figs. 4-7 at 0.979 / 1.008 /
    # 1.016 / 1.016 x the bound against 0.977 / 1.008 / 1.017 / 1.017, 2-7 % smoother,
    # 0.05 s later to capture; SITL (speed 2) Fig. 6 1.017 against 1.020, attitude control
    # level (in-process 1.022 / 1.021 / 1.030 / 1.026).
    feedforward_lead_s: float = field(default=0.12, metadata={"ge": 0.0})
    # The vertical acceleration is collective thrust: in position control it follows within
    # the motor's time constant (SIH T_TAU 0.05 s), not the tilt's. With the horizontal lead
    # the climbing hunters tracked vertically to 0.05 m while they lagged 0.35 m
    # horizontally, so they climbed first and bowed 0.23 m off the straight line (Fig. 5,
    # every hunter). 0.05 s (in-process, 5 seeds, Figs. 4-7 length / bound 0.977 / 1.011 /
    # 1.019 / 1.018 -> 0.977 / 1.008 / 1.018 / 1.017; 0.03 s flew the same). None: the
    # horizontal lead, which attitude control flies best with (the GCS's own vertical PI:
    # 0.05 s there gave 1.026 / 1.036 on Figs. 5-6 against 1.022 / 1.032);
    # mission.strategies.make_strategy picks it by control mode.
    feedforward_lead_z_s: float | None = field(default=0.05, metadata={"ge": 0.0})
    feedforward: VehicleFeedForward | None = field(default_factory=VehicleFeedForward)
    # After arrival: extra position gain (1/s) on top of the vehicle's (MPC_XY_P 0.95) as a
    # velocity feed-forward towards the live vertex, at most arrive_speed_max; 0: off.
    arrive_gain: float = field(default=1.0, metadata={"ge": 0.0})
    arrive_speed_max: float = field(default=1.0, metadata={"ge": 0.0})
    # The hunters that start at rest (:func:`stretchable`) and would arrive before the
    # last one fly their paths slower, to arrive with it (:func:`synchronized`; a moving
    # target: re-aimed at the vertex at that arrival, :meth:`PSOStrategy._intercept_together`).
    # Capture waits for the last hunter anyway; the others' jerk falls with the cube of
    # the slow-down.
    synchronize_arrival: bool = True
    # A detour's bends slow its flight (the curvature limit): a hunter whose trajectory
    # takes more than bend_loss_s (times the time scaling) over a straight line of its
    # length flown on the same time law gets up to plan_attempts PSO runs, and flies the
    # fastest. Fig. 6, 60 plans with the S-curve: the bend loss was 0.2-0.83 s (median
    # 0.32; one slowest hunter took 4.2 s, SITL captured at 4.74 s).
    plan_attempts: int = field(default=3, metadata={"ge": 1})
    bend_loss_s: float = field(default=0.4, metadata={"ge": 0.0})
    # The time law (gcs.hunt.trajectory): "min_jerk", the quintic lasting the time-optimal
    # flight plus min_jerk_extra_s, its slow last part overlapping the capture hold, or
    # "s_curve" (the jerk_time_s window), the fastest. 1.2 s, in-process, 5 seeds, Figs. 4-7
    # (against the S-curve at time scaling 1.1): capture 3.70 / 4.13 / 4.13 / 4.56 s (3.50 /
    # 3.89 / 3.96 / 4.32; bounds 2.87 / 3.31 / 3.31 / 3.88), RMS jerk 3.4 / 2.8 / 3.9 / 0.65
    # (5.8 / 4.1 / 4.7 / 0.84; sliding mode 3.7 / 5.2 / 6.3 / 1.42, flocking 1.6 / 2.9 / 7.5
    # / 0.92), lengths level (bench/bench_time_law.py).
    time_law: Literal["min_jerk", "s_curve"] = "min_jerk"
    min_jerk_extra_s: float = field(default=1.2, metadata={"ge": 0.0})
    # Time scaling (TrajectoryLimits.time_scaled): every trajectory flies the same path k
    # times slower than the limits allow (jerk / k^3). With the S-curve, k 1.0 -> 1.1:
    # capture 3.41 / 3.65 / 3.72 / 4.08 -> 3.50 / 3.89 / 3.96 / 4.32 s, RMS jerk 7.2 / 5.6 /
    # 6.1 / 1.38 -> 5.8 / 4.3 / 4.7 / 1.10 (bench/bench_time_law.py).
    time_scaling: float = field(default=1.0, metadata={"ge": 1.0})


@dataclass(frozen=True, eq=False)
class HuntPlan:
    """The current plan (for display / publishing): what was decided at ``time``.

    Each hunter's trajectory starts at its own ``starts[i]`` (absolute time): a replan that
    keeps a hunter's trajectory keeps its start; the newest plan's are ``time``.
    """

    time: float
    target: np.ndarray  # target position at plan time
    sysids: tuple[int, ...]
    obstacles: tuple[Obstacle, ...]
    offsets: np.ndarray  # (N, 3) formation offsets, indexed by vertex
    assignment: np.ndarray  # (N,) vertex index of each hunter (in sysids order)
    switched: bool
    paths: tuple[PlannedPath, ...]
    trajectories: tuple[Trajectory, ...]
    iterations: int
    starts: np.ndarray | None = None  # (N,) start time of each trajectory (None: all ``time``)
    fresh: np.ndarray | None = None  # (N,) bool: planned at ``time`` (others kept)
    target_velocity: np.ndarray | None = None  # the velocity the intercepts assumed

    def vertex_offset(self, i: int) -> np.ndarray:
        return self.offsets[self.assignment[i]]

    def start(self, i: int) -> float:
        return self.time if self.starts is None else float(self.starts[i])


# ---------------------------------------------------------------------------------------------
# moving obstacles: shape, centre, prediction

OBSTACLE_VELOCITY_WINDOW_S = 0.5  # centre differences over about this long estimate velocity
MOVING_SPEED = 0.02  # m/s: slower obstacles count as static
CHECK_STEP_S = 0.1  # the space-time feasibility check samples the trajectory this often
CHECK_HOLD_S = 1.0  # ... and the vertex this long after arrival
# ... at most this often (simulation s): the check looks ahead over the whole rest of every
# trajectory against the obstacles' predicted motion, so a look 0.2 s later misses nothing it
# could act on, and checking 20 hunters at every 20 Hz tick cost the GCS loop a third of a
# core (swarm20 in SITL)
CHECK_INTERVAL_S = 0.2
SWEEP_MAX_S = 6.0  # the swept volumes look at most this far ahead


# A stretch divides a trajectory's start speed too: it is made only while that steps the
# velocity set-point by less than this (a hunter at rest, or settling after the approach:
# Fig. 7's hunters start the hunt at up to 0.18 m/s)
STRETCH_STEP_MPS = 0.1


def stretchable(trajectory: Trajectory, duration: float) -> bool:
    """Whether ``trajectory`` may be stretched to ``duration`` (:data:`STRETCH_STEP_MPS`)."""
    k = duration / trajectory.duration if trajectory.duration > 0.0 else 1.0
    return trajectory.start_speed * (1.0 - 1.0 / max(k, 1.0)) < STRETCH_STEP_MPS


STATIC_TARGET_MPS = 0.05  # a target slower than this is static: arrival times are free


def arrival_time(trajectories: dict[int, Trajectory], kept: dict[int, float]) -> float:
    """When the last of the fresh ``trajectories`` and the ``kept`` ones (remaining flight
    time of each, s) arrives: what capture waits for."""
    return max([tr.duration for tr in trajectories.values()] + list(kept.values()), default=0.0)


def synchronized(
    trajectories: dict[int, Trajectory], kept: dict[int, float]
) -> dict[int, Trajectory]:
    """Toward a static target: the fresh ``trajectories`` (by hunter) stretched in time to
    arrive with the last of them and of the ``kept`` ones; those that start too fast to be
    slowed at once are left as they are (:func:`stretchable`). The formation closes all at
    once, and every early hunter flies the same path with less speed, acceleration and
    jerk (:meth:`Trajectory.stretched`). A moving target:
    :meth:`PSOStrategy._intercept_together`."""
    last = arrival_time(trajectories, kept)
    return {
        i: tr.stretched(last) if stretchable(tr, last) else tr
        for i, tr in trajectories.items()
    }


def _centre3(o: Obstacle) -> np.ndarray:
    c = np.asarray(o.center, dtype=float)
    return np.array([c[0], c[1], 0.0]) if isinstance(o, Cylinder) else c


def _shape(o: Obstacle) -> Obstacle:
    """The obstacle moved to the origin: equal for two pictures of one moving obstacle."""
    zero = (0.0, 0.0) if isinstance(o, Cylinder) else (0.0, 0.0, 0.0)
    return dataclasses.replace(o, center=zero)  # type: ignore[arg-type]


def _moved(o: Obstacle, d: np.ndarray) -> Obstacle:
    c = np.asarray(o.center, dtype=float) + np.asarray(d, dtype=float)[: len(o.center)]
    return dataclasses.replace(o, center=tuple(float(x) for x in c))  # type: ignore[arg-type]


def _size(o: Obstacle) -> float:
    if isinstance(o, Box):
        return float(min(o.half_sizes))
    return float(o.radius)


def swept(
    obstacles: Sequence[Obstacle], velocities: np.ndarray, horizon: float, inflation: float
) -> tuple[Obstacle, ...]:
    """Each moving obstacle's swept volume over ``[0, horizon]`` s at constant velocity, as
    copies spaced at most half its inflated size apart; static ones as they are."""
    out: list[Obstacle] = []
    for o, v in zip(obstacles, velocities, strict=True):
        speed = float(np.linalg.norm(v))
        if speed < MOVING_SPEED or horizon <= 0.0:
            out.append(o)
            continue
        step = 0.5 * (_size(o) + inflation) / speed
        m = int(math.ceil(horizon / step)) + 1
        out.extend(_moved(o, v * tk) for tk in np.linspace(0.0, horizon, m))
    return tuple(out)


class PSOStrategy:
    """Hungarian assignment + PSO paths + avoidance: the seed paper's method."""

    def __init__(self, config: PSOStrategyConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else PSOStrategyConfig()
        self.seed = seed
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._plan: HuntPlan | None = None
        self.replans = 0
        self._obs_shapes: tuple[Obstacle, ...] | None = None
        self._obs_history: list[tuple[float, np.ndarray]] = []
        self._obs_velocity = np.zeros((0, 3))
        self._checked_at = -np.inf

    @property
    def plan(self) -> HuntPlan | None:
        return self._plan

    @property
    def obstacle_velocities(self) -> np.ndarray:
        """(K, 3) the estimated velocity of each obstacle of the last picture (m/s)."""
        return self._obs_velocity

    def start_plan_later(self, delay: float) -> None:
        """The current plan's trajectories start ``delay`` s later than planned.

        A replan takes real time while the vehicles fly on; a caller that measures it
        (simulation time) starts the trajectories when the plan was ready instead of
        when it was asked for, so the first setpoints do not run ahead of the hunters.
        Only the trajectories the newest plan made move; kept ones keep their start.
        """
        plan = self._plan
        if plan is None or delay <= 0.0:
            return
        starts = plan.starts
        if starts is not None:
            fresh = plan.fresh if plan.fresh is not None else np.ones(starts.size, bool)
            starts = np.where(fresh, starts + delay, starts)
        self._plan = dataclasses.replace(plan, time=plan.time + delay, starts=starts)

    def vertex_offsets(self) -> dict[int, np.ndarray]:
        plan = self._plan
        if plan is None:
            return {}
        return {s: plan.vertex_offset(i) for i, s in enumerate(plan.sysids)}

    # -- the picture's obstacles ------------------------------------------------------------

    def _observe_obstacles(self, t: float, obstacles: tuple[Obstacle, ...]) -> None:
        """Velocity of each obstacle from its centre over the last ~0.5 s (same shapes in
        the same order; any other change restarts the estimate at zero)."""
        shapes = tuple(_shape(o) for o in obstacles)
        centres = np.array([_centre3(o) for o in obstacles]).reshape(-1, 3)
        if shapes != self._obs_shapes:
            self._obs_shapes = shapes
            self._obs_history = [(t, centres)]
            self._obs_velocity = np.zeros_like(centres)
            return
        hist = self._obs_history
        if t > hist[-1][0]:
            hist.append((t, centres))
        while len(hist) > 2 and hist[1][0] <= t - OBSTACLE_VELOCITY_WINDOW_S:
            hist.pop(0)
        t0, c0 = hist[0]
        if t - t0 > 1e-6:
            self._obs_velocity = (centres - c0) / (t - t0)

    def _moving(self) -> bool:
        v = self._obs_velocity
        return bool(v.size) and bool(np.any(np.linalg.norm(v, axis=1) >= MOVING_SPEED))

    def _blocked(
        self, traj: Trajectory, tau: float, goal_hold: np.ndarray, obstacles: tuple[Obstacle, ...]
    ) -> bool:
        """Whether the rest of ``traj`` (from ``tau``) and then ``CHECK_HOLD_S`` at
        ``goal_hold`` meet an obstacle moving at its estimated velocity (space-time), with
        the planner's vehicle radius and half its margin."""
        if not obstacles:
            return False
        cfg = self.config
        rest = max(traj.duration - tau, 0.0)
        dts = np.arange(0.0, rest + CHECK_HOLD_S + 1e-9, CHECK_STEP_S)
        pts = traj.sample(tau + dts)[0] if rest > 0.0 else np.repeat(goal_hold[None], dts.size, 0)
        pts = np.where((dts >= rest)[:, None], goal_hold[None], pts)
        grow = cfg.pso.vehicle_radius + 0.5 * cfg.pso.safety_margin
        for o, v in zip(obstacles, self._obs_velocity, strict=True):
            rel = pts - dts[:, None] * v[None, :]  # the obstacle stays, the points move back
            if np.any(penetration(inflated(o, grow), rel) > 0.0):
                return True
        return False

    # -- when to plan -----------------------------------------------------------------------

    def _needs_replan(
        self,
        t: float,
        sysids: tuple[int, ...],
        target: TargetState,
        obstacles: tuple[Obstacle, ...],
    ) -> bool:
        """A full re-plan (re-assignment; feasible trajectories are kept): no plan, other
        hunters, other obstacle shapes, or the replan period elapsed."""
        plan = self._plan
        if plan is None or plan.sysids != sysids:
            return True
        if t - plan.time < self.config.replan_interval:
            return False
        if tuple(_shape(o) for o in plan.obstacles) != tuple(_shape(o) for o in obstacles):
            return True
        period = self.config.replan_period
        return period is not None and t - plan.time >= period

    def _predicted_vertex(self, i: int, t: float, target: TargetState) -> np.ndarray:
        """Where hunter i's vertex will be when its trajectory ends (constant velocity)."""
        plan = self._plan
        assert plan is not None
        traj = plan.trajectories[i]
        remaining = max(plan.start(i) + traj.duration - t, 0.0)
        return target.position + target.velocity * remaining + plan.vertex_offset(i)

    def _stale(self, t: float, hunters: Sequence[HunterState], target: TargetState,
               obstacles: tuple[Obstacle, ...]) -> np.ndarray:
        """(N,) hunters whose trajectory must be re-planned: on the way, and the vertex's
        predicted position at arrival moved more than ``replan_distance`` from the
        trajectory's end, or the rest of it meets a moving obstacle."""
        plan = self._plan
        assert plan is not None
        n = len(hunters)
        out = np.zeros(n, dtype=bool)
        if t - plan.time < self.config.replan_interval:
            return out
        check = (
            bool(obstacles)
            and (self._moving() or plan.obstacles != obstacles)
            and t - self._checked_at >= CHECK_INTERVAL_S
        )
        if check:
            self._checked_at = t
        for i in range(n):
            traj = plan.trajectories[i]
            tau = t - plan.start(i)
            if tau >= traj.duration and not check:
                continue  # arrived: tracks the live vertex
            predicted = self._predicted_vertex(i, t, target)
            if tau < traj.duration and (
                float(np.linalg.norm(predicted - traj.end)) > self.config.replan_distance
            ):
                out[i] = True
            elif check:
                live = target.position + plan.vertex_offset(i)
                out[i] = self._blocked(traj, tau, traj.end if tau < traj.duration else live,
                                       obstacles)
        return out

    # -- planning ---------------------------------------------------------------------------

    def _plan_some(
        self,
        which: np.ndarray,
        pos: np.ndarray,
        vel: np.ndarray,
        vertices: np.ndarray,
        target: TargetState,
        obstacles: tuple[Obstacle, ...],
    ) -> tuple[dict[int, PlannedPath], dict[int, Trajectory], int]:
        """PSO paths and trajectories for the hunters ``which`` (indices) to intercept their
        vertices (``vertices``: at the plan time; they move with the target's velocity)."""
        cfg = self.config
        lim = self._limits()
        vt = target.velocity
        idx = [int(i) for i in which]
        if not idx:
            return {}, {}, 0
        # intercept: the vertex where it will be when the hunter arrives (constant target
        # velocity); the arrival time from the straight line's flight time, refined
        def flight(g: np.ndarray, i: int) -> float:
            return lim.flight_time(float(np.linalg.norm(g - pos[i])))

        eta = np.array([flight(vertices[i], i) for i in idx])
        for _ in range(3):
            goals = vertices[idx] + vt[None, :] * eta[:, None]
            eta = np.array([flight(g, i) for g, i in zip(goals, idx, strict=True)])
        goals = vertices[idx] + vt[None, :] * eta[:, None]
        arena = None
        if cfg.arena is not None:
            arena = (np.asarray(cfg.arena[0], float), np.asarray(cfg.arena[1], float))
        plan_obs: tuple[Obstacle, ...] = obstacles
        if self._moving():
            grow = cfg.pso.vehicle_radius + cfg.pso.safety_margin
            horizon = min(1.5 * float(eta.max()) + 0.5, SWEEP_MAX_S)
            plan_obs = swept(obstacles, self._obs_velocity, horizon, grow)
        result = plan_paths(pos[idx], goals, plan_obs, self._rng, cfg.pso, arena)
        paths = list(result.paths)
        if plan_obs is not obstacles and not all(p.feasible for p in paths):
            # the swept volume closes the way (e.g. the obstacle comes at the hunter): plan
            # around where the obstacles are; the space-time check re-plans if that fails
            plain = plan_paths(pos[idx], goals, obstacles, self._rng, cfg.pso, arena)
            paths = [p if p.feasible else q for p, q in zip(paths, plain.paths, strict=True)]
        trajs: dict[int, Trajectory] = {}
        out_paths: dict[int, PlannedPath] = {}
        for k, i in enumerate(idx):
            out_paths[i], trajs[i] = self._timed(paths[k], vel[i], vt, float(eta[k]))
        iterations = result.iterations
        # a detour's flight time depends on its bends as much as on its length: where the
        # bends cost much, run the swarm again for that hunter and fly the fastest
        for _ in range(cfg.plan_attempts - 1):
            slow = [k for k, i in enumerate(idx)
                    if out_paths[i].length > float(np.linalg.norm(goals[k] - pos[i])) + 1e-6
                    and self._bend_loss(out_paths[i], trajs[i])
                    > cfg.bend_loss_s * cfg.time_scaling]
            if not slow:
                break
            sub = [idx[k] for k in slow]
            again = plan_paths(pos[sub], goals[slow], plan_obs, self._rng, cfg.pso, arena)
            iterations += again.iterations
            for k, path in zip(slow, again.paths, strict=True):
                i = idx[k]
                if not path.feasible and out_paths[i].feasible:
                    continue
                timed = self._timed(path, vel[i], vt, float(eta[k]))
                if timed[1].duration < trajs[i].duration:
                    out_paths[i], trajs[i] = timed
        return out_paths, trajs, iterations

    def _bend_loss(self, path: PlannedPath, traj: Trajectory) -> float:
        """How much longer (s) the trajectory takes than a straight line of the path's length
        (from rest; a replan in flight starts faster, so it only looks better)."""
        law = traj.min_jerk_s > 0.0  # the S-curve where the minimum-jerk law gave way
        return traj.duration - self._limits().flight_time(path.length, min_jerk=law)

    def _timed(
        self, path: PlannedPath, vel: np.ndarray, vt: np.ndarray, planned: float,
        arrive: float = 0.0,
    ) -> tuple[PlannedPath, Trajectory]:
        """The path's trajectory from the hunter's velocity ``vel``, its end moved (blended
        along its length) to where the vertex will be on arrival (``vt`` the target's
        velocity; ``planned`` the arrival time the goal assumed): at the trajectory's real
        duration, or at ``arrive`` if that is later (to be stretched to it: the trajectory
        returned is not)."""
        pts = np.asarray(path.points, dtype=float)
        traj = self._parameterise(pts, vel)
        for _ in range(3):  # the moved end changes the duration a little: refine
            when = max(traj.duration, arrive)
            shift = vt * (when - planned)
            if float(np.linalg.norm(shift)) <= 1e-4:
                break
            seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
            frac = np.concatenate([[0.0], np.cumsum(seg)]) / max(float(seg.sum()), 1e-9)
            pts = pts + frac[:, None] * shift[None, :]
            planned = when
            traj = self._parameterise(pts, vel)
            length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
            path = dataclasses.replace(path, points=pts, length=length)
        return path, traj

    def _intercept_together(
        self,
        paths: dict[int, PlannedPath],
        trajs: dict[int, Trajectory],
        kept: dict[int, float],
        vel: np.ndarray,
        vt: np.ndarray,
        obstacles: tuple[Obstacle, ...],
    ) -> tuple[dict[int, PlannedPath], dict[int, Trajectory]]:
        """Arrival synchronisation against a moving target: each fresh hunter (at rest, or
        slow enough: :func:`stretchable`) that would arrive before the last one (fresh or
        ``kept``) re-aims at where its vertex will be at the last arrival and flies there
        stretched to arrive then. Only while that moves its end by at most
        ``replan_distance``, the re-aimed flight is still no later than the last one and
        may be stretched, and it meets no obstacle (the path was planned for its own end);
        otherwise the hunter keeps its own arrival."""
        last = arrival_time(trajs, kept)
        paths, trajs = dict(paths), dict(trajs)
        speed = float(np.linalg.norm(vt))
        for i, tr in list(trajs.items()):
            wait = last - tr.duration
            if wait <= 1e-6 or speed * wait > self.config.replan_distance:
                continue
            path, aimed = self._timed(paths[i], vel[i], vt, tr.duration, arrive=last)
            if (aimed.duration > last + 1e-6 or not stretchable(aimed, last)
                    or self._blocked(aimed, 0.0, aimed.end, obstacles)):
                continue
            paths[i], trajs[i] = path, aimed.stretched(last)
        return paths, trajs

    def _parameterise(self, pts: np.ndarray, vel: np.ndarray) -> Trajectory:
        tangent = pts[min(1, len(pts) - 1)] - pts[0]
        norm = float(np.linalg.norm(tangent))
        v0 = max(float(vel @ tangent) / norm, 0.0) if norm > 1e-9 else 0.0
        return time_parameterise(pts, self._limits(), v_start=v0)

    def _limits(self) -> TrajectoryLimits:
        lim = self.config.limits
        cfg = self.config
        extra = cfg.min_jerk_extra_s if cfg.time_law == "min_jerk" else None
        if (lim.jerk_time_s, lim.min_jerk_extra_s) != (cfg.jerk_time_s, extra):
            lim = dataclasses.replace(lim, jerk_time_s=cfg.jerk_time_s, min_jerk_extra_s=extra)
        return lim.time_scaled(cfg.time_scaling)

    @property
    def feedforward(self) -> VehicleFeedForward | None:
        """The vehicle model :class:`gcs.hunt.controller.HuntController` compensates with."""
        return self.config.feedforward

    def _replan(
        self,
        t: float,
        hunters: Sequence[HunterState],
        target: TargetState,
        obstacles: tuple[Obstacle, ...],
        only: np.ndarray | None = None,
    ) -> HuntPlan:
        """A new plan. ``only`` (N,) bool: re-plan just these hunters' trajectories, keep the
        assignment and the others'. Otherwise re-assign; a hunter that keeps its vertex
        keeps its trajectory while that still ends at its predicted vertex (within
        ``replan_distance``) and meets no obstacle, and one within ``lock_radius`` of its
        vertex gets none (it tracks the live vertex)."""
        cfg = self.config
        n = len(hunters)
        sysids = tuple(h.sysid for h in hunters)
        pos = np.array([h.position for h in hunters])
        vel = np.array([h.velocity for h in hunters])
        offsets = cfg.formation.offsets(n)
        vertices = target.position[None, :] + offsets
        old = self._plan if self._plan is not None and self._plan.sysids == sysids else None
        current = None if old is None else old.assignment
        if only is not None and old is not None:
            assignment, switched = old.assignment, False
            keep = ~only
        else:
            decision = reassign(
                current,
                pos,
                vertices,
                target.position,
                cfg.assignment_cost,
                cfg.switch_margin_rel,
                cfg.switch_margin_abs,
                cfg.lock_radius,
            )
            assignment, switched = decision.assignment, decision.switched
            keep = np.zeros(n, dtype=bool)
            if old is not None:
                same = assignment == old.assignment
                for i in (int(k) for k in np.flatnonzero(same)):
                    traj = old.trajectories[i]
                    tau = t - old.start(i)
                    if tau >= traj.duration:
                        continue  # arrived: decided below (lock radius)
                    predicted = self._predicted_vertex(i, t, target)
                    keep[i] = float(np.linalg.norm(predicted - traj.end)) <= (
                        cfg.replan_distance
                    ) and not self._blocked(traj, tau, traj.end, obstacles)
        goals = vertices[assignment]
        locked = (
            np.zeros(n, dtype=bool)
            if current is None
            else (assignment == current) & (np.linalg.norm(pos - goals, axis=1) <= cfg.lock_radius)
        )
        if old is not None:
            # an arrived hunter near its vertex keeps tracking it (no one-step lag)
            locked &= np.array([t - old.start(i) >= old.trajectories[i].duration or not keep[i]
                                for i in range(n)])
        keep &= ~locked
        todo = np.flatnonzero(~keep & ~locked)
        paths, trajs, iterations = self._plan_some(todo, pos, vel, goals, target, obstacles)
        if cfg.synchronize_arrival:
            kept = {int(i): old.start(int(i)) + old.trajectories[int(i)].duration - t
                    for i in np.flatnonzero(keep)} if old is not None else {}
            if float(np.linalg.norm(target.velocity)) < STATIC_TARGET_MPS:
                trajs = synchronized(trajs, kept)
            else:
                paths, trajs = self._intercept_together(paths, trajs, kept, vel,
                                                        target.velocity, obstacles)
        starts = np.full(n, float(t))
        all_paths: list[PlannedPath] = []
        trajectories: list[Trajectory] = []
        for i in range(n):
            if keep[i] and old is not None:
                trajectories.append(old.trajectories[i])
                all_paths.append(old.paths[i])
                starts[i] = old.start(i)
            elif locked[i]:
                trajectories.append(time_parameterise(goals[i][None], cfg.limits))
                all_paths.append(
                    old.paths[i] if old is not None
                    else PlannedPath(goals[i][None], np.zeros((0, 3)), 0.0, 0.0)
                )
            else:
                trajectories.append(trajs[i])
                all_paths.append(paths[i])
        self.replans += 1
        log.info(
            "replan %d at t=%.2f: %d obstacle(s), hunters %s re-planned, lengths %s m, "
            "flight times %s s",
            self.replans,
            t,
            len(obstacles),
            [sysids[i] for i in todo],
            [round(paths[int(i)].length, 2) for i in todo],
            [round(trajectories[int(i)].duration, 2) for i in todo],
        )
        return HuntPlan(
            time=float(t),
            target=target.position.copy(),
            sysids=sysids,
            obstacles=obstacles,
            offsets=offsets,
            assignment=assignment,
            switched=switched,
            paths=tuple(all_paths),
            trajectories=tuple(trajectories),
            iterations=iterations,
            starts=starts,
            fresh=~keep,
            target_velocity=target.velocity.copy(),
        )

    def step(
        self,
        t: float,
        hunters: Sequence[HunterState],
        target: TargetState,
        obstacles: Sequence[Obstacle],
    ) -> list[Setpoint]:
        if not hunters:
            return []
        cfg = self.config
        obstacles = tuple(obstacles)
        sysids = tuple(h.sysid for h in hunters)
        self._observe_obstacles(t, obstacles)
        if self._needs_replan(t, sysids, target, obstacles):
            self._plan = self._replan(t, hunters, target, obstacles)
        else:
            stale = self._stale(t, hunters, target, obstacles)
            if stale.any():
                self._plan = self._replan(t, hunters, target, obstacles, only=stale)
        plan = self._plan
        assert plan is not None
        n = len(hunters)
        pos_sp = np.empty((n, 3))
        vel_sp = np.empty((n, 3))
        acc_sp = np.empty((n, 3))
        # the tilt (x, y) and the thrust (z) take this long to follow: ask for them early
        lead_xy = cfg.feedforward_lead_s
        lead_z = lead_xy if cfg.feedforward_lead_z_s is None else cfg.feedforward_lead_z_s
        for i, traj in enumerate(plan.trajectories):
            tau = t - plan.start(i)
            if tau < traj.duration:
                pos_sp[i], vel_sp[i], acc_sp[i] = traj.sample(tau)
                if lead_xy > 0.0:
                    acc_sp[i, :2] = traj.sample(tau + lead_xy)[2][:2]
                if lead_z > 0.0:
                    acc_sp[i, 2] = traj.sample(tau + lead_z)[2][2]
            else:  # arrived: track the live vertex
                pos_sp[i] = target.position + plan.vertex_offset(i)
                vel_sp[i] = target.velocity
                acc_sp[i] = 0.0
                if cfg.arrive_gain > 0.0:
                    # the vehicle's own position loop alone creeps in (~1 s per e-fold)
                    push = cfg.arrive_gain * (pos_sp[i] - np.asarray(hunters[i].position))
                    norm_push = float(np.linalg.norm(push))
                    if norm_push > cfg.arrive_speed_max:
                        push *= cfg.arrive_speed_max / norm_push
                    vel_sp[i] = vel_sp[i] + push
        if cfg.avoidance is not None and n > 1:
            q = np.array([h.position for h in hunters])
            p = np.array([h.velocity for h in hunters])
            active = np.array([h.in_air for h in hunters])
            u = avoidance_accel(q, p, cfg.avoidance, active)
            acc_sp += u
            nudge = cfg.nudge_gain * u
            norm = np.linalg.norm(nudge, axis=1, keepdims=True)
            nudge *= np.minimum(1.0, cfg.nudge_max / np.maximum(norm, 1e-12))
            pos_sp += nudge
        if obstacles and cfg.guard is not None:
            q = np.array([h.position for h in hunters])
            pos_sp, vel_sp, acc_sp = guard_setpoints(
                q, pos_sp, vel_sp, acc_sp, obstacles, cfg.guard
            )
        out = []
        for i, h in enumerate(hunters):
            d = target.position[:2] - h.position[:2]
            yaw = float(np.arctan2(d[1], d[0])) if float(np.hypot(*d)) > 0.1 else None
            out.append(
                Setpoint(
                    sysid=h.sysid,
                    position=pos_sp[i],
                    velocity=vel_sp[i],
                    acceleration=acc_sp[i],
                    yaw=yaw,
                )
            )
        return out
