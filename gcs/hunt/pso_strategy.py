"""The paper's method as a :class:`~gcs.hunt.strategy.Strategy` (Fig. 3 flow chart).

Replan (assign + PSO + time-parameterise) when there is no plan, the hunters
changed, an obstacle changed, the replan period elapsed, or the target moved
more than ``replan_distance`` from where it was at the last plan while some
hunter is still on its way. A replan:

1. places the formation on the target and re-assigns vertices with the
   cosine cost and hysteresis (:func:`gcs.hunt.allocation.reassign`: switch
   only for a clear gain, never for a hunter already locked on its vertex);
2. plans PSO paths from the hunters' current positions to their vertices;
3. time-parameterises each path, starting at the hunter's current speed
   along the path. A hunter that keeps its vertex and is already within
   ``lock_radius`` of it gets no new trajectory: it keeps tracking.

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
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gcs.hunt.allocation import CostName, reassign
from gcs.hunt.avoidance import AvoidanceParams, avoidance_accel
from gcs.hunt.formation import Formation
from gcs.hunt.obstacle_guard import GuardParams, guard_setpoints
from gcs.hunt.obstacles import Obstacle
from gcs.hunt.pso import PlannedPath, PSOParams, plan_paths
from gcs.hunt.strategy import HunterState, Setpoint, TargetState
from gcs.hunt.trajectory import Trajectory, TrajectoryLimits, time_parameterise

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


@dataclass(frozen=True, eq=False)
class HuntPlan:
    """The current plan (for display / publishing): what was decided at ``time``."""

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

    def vertex_offset(self, i: int) -> np.ndarray:
        return self.offsets[self.assignment[i]]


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

    @property
    def plan(self) -> HuntPlan | None:
        return self._plan

    def start_plan_later(self, delay: float) -> None:
        """The current plan's trajectories start ``delay`` s later than planned.

        A replan takes real time while the vehicles fly on; a caller that measures it
        (simulation time) starts the trajectories when the plan was ready instead of
        when it was asked for, so the first setpoints do not run ahead of the hunters.
        """
        if self._plan is not None and delay > 0.0:
            self._plan = dataclasses.replace(self._plan, time=self._plan.time + delay)

    def vertex_offsets(self) -> dict[int, np.ndarray]:
        plan = self._plan
        if plan is None:
            return {}
        return {s: plan.vertex_offset(i) for i, s in enumerate(plan.sysids)}

    def _needs_replan(
        self,
        t: float,
        sysids: tuple[int, ...],
        target: TargetState,
        obstacles: tuple[Obstacle, ...],
    ) -> bool:
        plan = self._plan
        if plan is None or plan.sysids != sysids:
            return True
        if t - plan.time < self.config.replan_interval:
            return False
        if plan.obstacles != obstacles:
            return True
        period = self.config.replan_period
        if period is not None and t - plan.time >= period:
            return True
        moved = float(np.linalg.norm(target.position - plan.target))
        if moved > self.config.replan_distance:
            en_route = any(t - plan.time < tr.duration for tr in plan.trajectories)
            return en_route
        return False

    def _replan(
        self,
        t: float,
        hunters: Sequence[HunterState],
        target: TargetState,
        obstacles: tuple[Obstacle, ...],
    ) -> HuntPlan:
        cfg = self.config
        n = len(hunters)
        sysids = tuple(h.sysid for h in hunters)
        pos = np.array([h.position for h in hunters])
        vel = np.array([h.velocity for h in hunters])
        offsets = cfg.formation.offsets(n)
        vertices = target.position[None, :] + offsets
        current = None
        if self._plan is not None and self._plan.sysids == sysids:
            current = self._plan.assignment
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
        goals = vertices[decision.assignment]
        arena = None
        if cfg.arena is not None:
            arena = (np.asarray(cfg.arena[0], float), np.asarray(cfg.arena[1], float))
        result = plan_paths(pos, goals, obstacles, self._rng, cfg.pso, arena)
        # hunters kept on their vertex and already within the lock radius keep
        # tracking the live vertex: no new trajectory (avoids a one-step lag)
        kept = (
            np.zeros(n, dtype=bool)
            if current is None
            else (
                (decision.assignment == current)
                & (np.linalg.norm(pos - goals, axis=1) <= cfg.lock_radius)
            )
        )
        trajectories = []
        for i, path in enumerate(result.paths):
            if kept[i]:
                trajectories.append(time_parameterise(goals[i][None], cfg.limits))
                continue
            pts = path.points
            tangent = pts[min(1, len(pts) - 1)] - pts[0]
            norm = float(np.linalg.norm(tangent))
            v0 = max(float(vel[i] @ tangent) / norm, 0.0) if norm > 1e-9 else 0.0
            trajectories.append(time_parameterise(pts, cfg.limits, v_start=v0))
        self.replans += 1
        log.info(
            "replan %d at t=%.2f: %d obstacle(s), lengths %s m, infeasible %s",
            self.replans,
            t,
            len(obstacles),
            [round(p.length, 2) for p in result.paths],
            [s for s, p in zip(sysids, result.paths, strict=True) if not p.feasible],
        )
        return HuntPlan(
            time=float(t),
            target=target.position.copy(),
            sysids=sysids,
            obstacles=obstacles,
            offsets=offsets,
            assignment=decision.assignment,
            switched=decision.switched,
            paths=result.paths,
            trajectories=tuple(trajectories),
            iterations=result.iterations,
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
        if self._needs_replan(t, sysids, target, obstacles):
            self._plan = self._replan(t, hunters, target, obstacles)
        plan = self._plan
        assert plan is not None
        tau = t - plan.time
        n = len(hunters)
        pos_sp = np.empty((n, 3))
        vel_sp = np.empty((n, 3))
        acc_sp = np.empty((n, 3))
        for i, traj in enumerate(plan.trajectories):
            if tau < traj.duration:
                pos_sp[i], vel_sp[i], acc_sp[i] = traj.sample(tau)
            else:  # arrived: track the live vertex
                pos_sp[i] = target.position + plan.vertex_offset(i)
                vel_sp[i] = target.velocity
                acc_sp[i] = 0.0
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
