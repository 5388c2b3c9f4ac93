"""Builds a scenario's strategy by name: the paper's method and the two baselines.

``scenario.strategy.params`` overrides the baselines' gains (fields of
:class:`gcs.hunt.flocking.FlockingParams` / :class:`gcs.hunt.sliding_mode.SlidingModeParams`);
an unknown key raises :class:`StrategyUnavailable` (a ValueError) naming it.
"""

from __future__ import annotations

from gcs.hunt.flocking import FlockingParams, FlockingStrategy
from gcs.hunt.pso_strategy import PSOStrategy, PSOStrategyConfig
from gcs.hunt.reference import params_from_mapping
from gcs.hunt.sliding_mode import SlidingModeParams, SlidingModeStrategy
from gcs.hunt.strategy import Strategy
from gcs.hunt.trajectory import TrajectoryLimits
from mission.scenario import Scenario

AVAILABLE = ("pso", "flocking", "sliding_mode")


class StrategyUnavailable(ValueError):
    pass


def make_strategy(scenario: Scenario) -> Strategy:
    name = scenario.strategy.name
    if name == "pso":
        b = scenario.arena.bounds
        config = PSOStrategyConfig(
            formation=scenario.formation,
            limits=TrajectoryLimits(v_max=scenario.limits.v_max, a_max=scenario.limits.a_max),
            arena=(tuple(b.lower), tuple(b.upper)),
        )
        return PSOStrategy(config, seed=scenario.seed)
    if name in ("flocking", "sliding_mode"):
        b = scenario.arena.bounds
        limits = TrajectoryLimits(v_max=scenario.limits.v_max, a_max=scenario.limits.a_max)
        arena = (tuple(b.lower), tuple(b.upper))
        cls, params_cls = ((FlockingStrategy, FlockingParams) if name == "flocking"
                           else (SlidingModeStrategy, SlidingModeParams))
        try:
            params = params_from_mapping(params_cls, scenario.strategy.params, name)
        except ValueError as e:
            raise StrategyUnavailable(str(e)) from e
        return cls(params, formation=scenario.formation, limits=limits, arena=arena)
    raise StrategyUnavailable(
        f"strategy.name: {name!r} is not implemented yet (available: {', '.join(AVAILABLE)})"
    )
