"""A last line of defence between a hunter's setpoint and the obstacles.

The PSO plan keeps its paths ``vehicle_radius + safety_margin`` clear of every
obstacle, but a hunter follows its setpoint with some lag, the inter-agent
avoidance nudges setpoints, and a replan can start next to an obstacle. The
guard (not in the paper; an artificial-potential term as the sliding-mode
baseline uses) works on what is actually commanded, pure and vectorised over
hunters:

- within ``influence_m`` of an obstacle's surface (centre distance minus the
  vehicle radius), a repulsive acceleration along the outward normal,
  ``gain * (1/c - 1/influence)`` capped at ``max_accel``, and the velocity
  setpoint's component into the obstacle is removed;
- a position setpoint closer than ``keep_out_m`` to an obstacle is pushed out
  along the normal to ``keep_out_m``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gcs.hunt.obstacles import Obstacle, signed_distance, surface_normals
from protocol.constants import VEHICLE_RADIUS_M


@dataclass(frozen=True)
class GuardParams:
    """The guard's vehicle radius, influence and keep-out clearances (m), gain and cap."""

    vehicle_radius_m: float = VEHICLE_RADIUS_M
    # edge clearance where repulsion starts: below the plans' margin (0.25) less the tracking
    # error (0.1), so a hunter flying its plan is not pushed (0.3 against a 0.25 margin pushed
    # Fig. 6's hunter round the pillar: 1.040 against 1.027 x the bare-pillar bound, 5 seeds)
    influence_m: float = 0.15
    keep_out_m: float = 0.1  # minimum edge clearance of a position setpoint
    gain: float = 1.5  # m^2/s^2
    max_accel: float = 6.0  # m/s^2


def guard_setpoints(
    positions: np.ndarray,
    pos_sp: np.ndarray,
    vel_sp: np.ndarray,
    acc_sp: np.ndarray,
    obstacles: Sequence[Obstacle],
    params: GuardParams = GuardParams(),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, velocity, acceleration) setpoints (N, 3) made safe against the obstacles.

    ``positions`` are where the hunters are now. Returns new arrays.
    """
    pos_sp, vel_sp, acc_sp = (np.array(a, dtype=float) for a in (pos_sp, vel_sp, acc_sp))
    q = np.asarray(positions, dtype=float)
    r = params.vehicle_radius_m
    for o in obstacles:
        clearance = signed_distance(o, q) - r
        near = clearance < params.influence_m
        if np.any(near):
            n = surface_normals(o, q[near])
            c = np.maximum(clearance[near], 0.05)
            mag = np.minimum(params.gain * (1.0 / c - 1.0 / params.influence_m), params.max_accel)
            acc_sp[near] += mag[:, None] * n
            into = np.einsum("ij,ij->i", vel_sp[near], n)
            vel_sp[near] -= np.minimum(into, 0.0)[:, None] * n
        sp_clear = signed_distance(o, pos_sp) - r
        inside = sp_clear < params.keep_out_m
        if np.any(inside):
            n = surface_normals(o, pos_sp[inside])
            pos_sp[inside] += (params.keep_out_m - sp_clear[inside])[:, None] * n
    return pos_sp, vel_sp, acc_sp
