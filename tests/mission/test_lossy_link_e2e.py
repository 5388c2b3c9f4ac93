"""Commands that survive loss: Fig. 5 flown by real vehicle processes through a UDP
proxy that drops (and delays) datagrams both ways, as a poor radio link does. The phase
commands are resent until the vehicles' state shows them done; the hunt captures.
(bench/bench_loss.py flies 10 + 10 runs for the success rate.)"""

from __future__ import annotations

import pytest

from mission import api
from mission.scenario import find_scenario, load_scenario, scenario_from_dict
from tests.udp_proxy import LossyProxy

pytestmark = pytest.mark.timeout(240)


def _scenario(arena: str, speed: float | None = None):
    d = load_scenario(find_scenario("fig5")).to_dict()
    d["arena"]["name"] = arena
    return scenario_from_dict(d, f"fig5-{arena}").with_overrides(speed_factor=speed)


async def _fly(tmp_path, loss: float, jitter_s: float, seed: int, speed: float | None = None):
    scenario = _scenario(f"lossy{seed}", speed)
    async with LossyProxy(4, gcs_base_port=24540, loss=loss, jitter_s=jitter_s, seed=seed) as px:
        async with api.connect(
            scenario, mode="sitl", out_dir=tmp_path, connections=px.gcs_connections, plots=False
        ) as m:
            await m.takeoff()
            await m.fly_to_starts()
            captured = await m.hunt()
            await m.land()
        return captured, px.loss_seen(), m.report


async def test_fig5_captures_at_20_percent_loss_both_ways(tmp_path):
    captured, loss, report = await _fly(tmp_path, loss=0.20, jitter_s=0.0, seed=1)
    assert 0.17 < loss < 0.23  # the proxy really dropped a fifth
    assert captured and report is not None and report["outcome"] == "captured"
    assert report["collisions"] == 0


async def test_fig5_captures_at_5_percent_loss_and_100_ms_jitter(tmp_path):
    # Jitter is wall time: at speed 4 it is 0.4 s of simulation, two fifths of PX4's 1 s
    # offboard-loss timeout, and on a loaded 2-core machine the vehicles once held only
    # 2.8x and all four fell to Hold. At speed 2 it is 0.2 s, with room for a busy machine.
    captured, loss, report = await _fly(tmp_path, loss=0.05, jitter_s=0.1, seed=2, speed=2.0)
    assert 0.03 < loss < 0.07
    assert captured and report is not None and report["outcome"] == "captured"
