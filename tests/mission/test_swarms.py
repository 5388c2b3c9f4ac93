"""The shipped swarm scenarios (8, 12 and 20 hunters among pillars and a moving sphere),
in-process (lockstep, deterministic): each captures with no collision, and its formation
keeps every pair of vertices out of the avoidance term's cylinders and the downwash."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.hunt.avoidance import DEFAULT_AVOIDANCE
from mission.analysis.compare import RunSpec, execute_spec
from mission.scenario.schema import find_scenario, load_scenario
from protocol.constants import VEHICLE_RADIUS_M

SWARMS = {"swarm8": 8, "swarm12": 12, "swarm20": 20}


@pytest.mark.parametrize("name", SWARMS)
def test_formation_pairs_are_clear_of_avoidance_and_wash(name):
    sc = load_scenario(find_scenario(name))
    assert sc.vehicles.count == SWARMS[name] and len(sc.obstacles) >= 4
    assert any("velocity" in o for o in sc.obstacles)  # one moving obstacle
    u = sc.formation.offsets(sc.vehicles.count)
    d = u[:, None, :] - u[None, :, :]
    iu = np.triu_indices(len(u), 1)
    dxy = np.hypot(d[..., 0], d[..., 1])[iu]
    dz = np.abs(d[..., 2])[iu]
    a = DEFAULT_AVOIDANCE
    assert not np.any((dxy < a.r_sens) & (dz < a.h_sens))  # sensing cylinder: no push
    assert not np.any((dxy < a.wash_radius) & (dz < a.wash_height))  # wash column
    assert not np.any(dxy < 0.25 + 0.15 * dz)  # the emulator's downwash cone
    assert dxy.min() > 2 * VEHICLE_RADIUS_M + 0.45  # landing straight down: no contact


@pytest.mark.parametrize("name", SWARMS)
def test_swarm_captures_without_collision(tmp_path, name):
    r = execute_spec(RunSpec(name, "pso", 1, tmp_path / name, plots=False))
    assert r["captured"], r
    assert r["collisions"] == 0
    assert r["min_separation_m"] > 2 * VEHICLE_RADIUS_M
    assert r["min_obstacle_clearance_m"] > VEHICLE_RADIUS_M
    assert r["total_path_length_m"] <= 1.2 * r["lower_bound_m"]
