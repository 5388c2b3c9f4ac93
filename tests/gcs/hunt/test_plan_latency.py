"""A plan that took time to compute starts when it is ready (SITL planning latency)."""

from __future__ import annotations

import numpy as np

from gcs.hunt.pso_strategy import PSOStrategy
from gcs.hunt.strategy import HunterState, TargetState

STARTS = [(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 4)]


def hunters():
    return [HunterState(i + 1, np.array(p, float)) for i, p in enumerate(STARTS)]


def test_start_plan_later_delays_the_trajectories():
    target = TargetState(np.array([0.0, 0.0, 8.0]))
    late, on_time = PSOStrategy(seed=3), PSOStrategy(seed=3)
    first = late.step(10.0, hunters(), target, [])
    on_time.step(10.0, hunters(), target, [])
    late.start_plan_later(0.4)  # planning took 0.4 s of simulation time
    delayed = late.step(10.4, hunters(), target, [])
    reference = on_time.step(10.0, hunters(), target, [])
    for a, b, c in zip(delayed, reference, first, strict=True):
        np.testing.assert_allclose(a.position, b.position)  # 0.4 s later, still the start
        np.testing.assert_allclose(a.position, c.position)
    later = late.step(11.4, hunters(), target, [])
    expected = on_time.step(11.0, hunters(), target, [])
    for a, b in zip(later, expected, strict=True):
        np.testing.assert_allclose(a.position, b.position)
    assert late.replans == on_time.replans == 1
