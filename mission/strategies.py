"""Builds a scenario's strategy by name: the paper's method and the two baselines.

``scenario.strategy.params`` sets the strategy's parameters, read by
:func:`gcs.hunt.reference.params_from_mapping` (pydantic): for ``pso`` the fields of
:class:`gcs.hunt.pso_strategy.PSOStrategyConfig` and, at the same level, of the planner's
:class:`gcs.hunt.pso.PSOParams` (``n_particles = 60``), with ``avoidance`` and ``guard``
as tables; ``formation``, ``limits`` and the arena come from the scenario's own tables and
the planning step (``replan_interval``) from ``limits.dt``. For the baselines the fields of
:class:`gcs.hunt.flocking.FlockingParams` / :class:`gcs.hunt.sliding_mode.SlidingModeParams`.
The scenario loader calls :func:`strategy_params` so a bad table stops the run before any
process starts; a problem is a :class:`StrategyParamsError` naming the key
(``strategy.params.n_particles``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from pydantic import ValidationError

from gcs.hunt.flocking import FlockingParams, FlockingStrategy
from gcs.hunt.obstacles import ATTITUDE_MARGIN
from gcs.hunt.pso_strategy import PSOStrategy, PSOStrategyConfig
from gcs.hunt.reference import params_from_mapping, params_model
from gcs.hunt.sliding_mode import SlidingModeParams, SlidingModeStrategy
from gcs.hunt.strategy import Strategy
from gcs.hunt.trajectory import TrajectoryLimits
from mission.errors import UserError
from world_emulator.schema import problem

if TYPE_CHECKING:  # mission.scenario's loader imports this module
    from gcs.hunt.controller import ControlMode
    from mission.scenario import Scenario

AVAILABLE = ("pso", "flocking", "sliding_mode")

# what a table of each strategy's parameters is read as (see params_from_mapping)
_PARAMS: dict[str, tuple[type, dict[str, tuple[str, ...]]]] = {
    "pso": (
        PSOStrategyConfig,
        {"exclude": ("formation", "limits", "arena", "replan_interval"), "flatten": ("pso",)},
    ),
    "flocking": (FlockingParams, {}),
    "sliding_mode": (SlidingModeParams, {}),
}


class StrategyUnavailable(UserError):
    """A strategy that cannot be built from the scenario (exit 2)."""


class StrategyParamsError(StrategyUnavailable):
    """A bad ``strategy.params`` table; ``str()`` is ``"<key>: <problem>"``."""

    def __init__(self, key: str, problem: str) -> None:
        self.key = key
        self.problem = problem
        super().__init__(f"{key}: {problem}")

    def __reduce__(self) -> tuple[type, tuple[str, str]]:
        # `compare --jobs` sends a worker's error back through pickle, which would otherwise
        # call __init__ with the message alone and break the pool instead of naming the key
        return type(self), (self.key, self.problem)


def strategy_params(name: str, params: Mapping[str, Any] | None) -> Any:
    """The typed parameters of strategy ``name`` from a ``strategy.params`` table
    (defaults for what it does not set); StrategyParamsError naming the key."""
    if name not in _PARAMS:
        raise StrategyUnavailable(
            f"strategy.name: {name!r} is not implemented yet (available: {', '.join(AVAILABLE)})"
        )
    cls, how = _PARAMS[name]
    data = dict(params or {})
    try:
        return params_from_mapping(cls, data, name, **how)
    except ValidationError as exc:
        key, what = problem(exc, data)
        if what == "unknown key" and "." not in key and "[" not in key:
            known = sorted(params_model(cls, how.get("exclude", ()), how.get("flatten", ()))
                           .model_fields)
            what = f"unknown {name} parameter (known: {', '.join(known)})"
        raise StrategyParamsError(f"strategy.params.{key}" if key else "strategy.params",
                                  what) from None


def make_strategy(scenario: Scenario, control: ControlMode | None = None) -> Strategy:
    """The scenario's strategy for a run in ``control`` mode (None: the scenario's)."""
    name = scenario.strategy.name
    params = strategy_params(name, scenario.strategy.params)
    control = control or scenario.control.mode
    b = scenario.arena.bounds
    limits = TrajectoryLimits(v_max=scenario.limits.v_max, a_max=scenario.limits.a_max)
    arena = (b.lower, b.upper)
    if name == "pso":
        given = scenario.strategy.params
        if control == "attitude" and "safety_margin" not in given:
            # the obstacle margin is room for the tracking error, larger in attitude control
            params = dataclasses.replace(
                params, pso=dataclasses.replace(params.pso, safety_margin=ATTITUDE_MARGIN)
            )
        if control == "attitude" and "feedforward_lead_z_s" not in given:
            # the GCS's own vertical PI flies best with the horizontal lead (PSOStrategyConfig)
            params = dataclasses.replace(params, feedforward_lead_z_s=None)
        config = dataclasses.replace(
            params,
            formation=scenario.formation,
            limits=limits,
            arena=arena,
            replan_interval=scenario.limits.dt,
        )
        return PSOStrategy(config, seed=scenario.seed)
    cls = FlockingStrategy if name == "flocking" else SlidingModeStrategy
    return cls(params, formation=scenario.formation, limits=limits, arena=arena)
