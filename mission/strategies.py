"""Builds a scenario's strategy by name: the paper's method now, the baselines later."""

from __future__ import annotations

from gcs.hunt.pso_strategy import PSOStrategy, PSOStrategyConfig
from gcs.hunt.strategy import Strategy
from gcs.hunt.trajectory import TrajectoryLimits
from mission.scenario import Scenario

AVAILABLE = ("pso",)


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
    raise StrategyUnavailable(
        f"strategy.name: {name!r} is not implemented yet (available: {', '.join(AVAILABLE)})"
    )
