"""A hunter that loses its link mid-hunt: reported lost, the others keep their vertices,
reported back when its link returns. Real processes; the link is cut by freezing the
vehicle process (SIGSTOP), as a radio dropout looks to the GCS."""

from __future__ import annotations

import asyncio
import os
import signal

import numpy as np
import pytest

from gcs.fleet import LinkBack, LinkLost
from mission.backends.mavlink import MavlinkBackend
from mission.hunt import fly_hunt
from mission.run import RunOptions, open_backend
from mission.scenario import find_scenario, load_scenario, scenario_from_dict
from mission.strategies import make_strategy

pytestmark = pytest.mark.timeout(180)


async def test_link_loss_mid_hunt(tmp_path):
    base = load_scenario(find_scenario("fig7")).to_dict()
    base["time_limit_s"] = 30.0
    base["arena"]["name"] = "link-loss"
    scenario = scenario_from_dict(base, "fig7-link-loss")
    strategy = make_strategy(scenario)
    backend = await open_backend(scenario, RunOptions(out_dir=tmp_path))
    assert isinstance(backend, MavlinkBackend) and backend.launcher is not None
    seen: list = []

    async def collect(subscription) -> None:
        async for ev in subscription:  # ends when the fleet closes
            if isinstance(ev, LinkLost | LinkBack) and ev.sysid == 4:
                seen.append(ev)

    collector = asyncio.ensure_future(collect(backend.fleet.events()))
    victim = next(c for c in backend.launcher.children if c.name == "vehicle3").proc  # sysid 4
    marks: dict[str, float] = {}
    vertices_before: dict[int, np.ndarray] = {}

    def on_progress(p) -> None:
        if p.phase not in ("hunt", "captured"):  # fig7 is captured by 10 s and tracked on
            return
        if "stopped" not in marks and p.t > 10.0:
            vertices_before.update({s: o.copy() for s, o in strategy.vertex_offsets().items()})
            os.kill(victim.pid, signal.SIGSTOP)
            marks["stopped"] = p.t
        elif "stopped" in marks and "resumed" not in marks and p.t > 20.0:
            os.kill(victim.pid, signal.SIGCONT)
            marks["resumed"] = p.t

    try:
        result = await fly_hunt(scenario, backend, on_progress=on_progress, strategy=strategy)
    finally:
        if victim.poll() is None:
            os.kill(victim.pid, signal.SIGCONT)
        await backend.close()
    await asyncio.wait_for(collector, 5.0)
    assert "stopped" in marks and "resumed" in marks
    assert [type(e) for e in seen[:2]] == [LinkLost, LinkBack], seen
    assert seen[0].silent_s < 3.5
    # The remaining hunters kept their vertices and sit on them at the end.
    after = strategy.vertex_offsets()
    rec = result.recording
    errors = np.linalg.norm(rec.positions[-1] - rec.vertices[-1], axis=1)
    for sysid in (1, 2, 3):
        np.testing.assert_allclose(after[sysid], vertices_before[sysid])
        assert errors[sysid - 1] < 0.3
