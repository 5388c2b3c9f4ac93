"""Couples one vehicle model to the simulated world: downwash, collisions, published truth.

Runs inside the vehicle process, between the model and the zenoh WorldLink.
Every ``UPDATE_DIVIDER`` steps (25 Hz simulation time) it publishes this
vehicle's truth, reads the neighbours' and the obstacles, recomputes the
downwash force felt here (held constant in between) and checks for contact.
Frames: the world is ENU; the model is NED around its home (on the ground at
``home_en``). This is the one place in the emulator that maps the model into
the world ENU frame (telemetry only offsets north/east for the geodetic
projection of GLOBAL_POSITION_INT); the formulas are :mod:`protocol.frames`'.
"""

from __future__ import annotations

import logging
from typing import Protocol

import numpy as np

from protocol.frames import Vec3, ned_to_enu, point_ned_to_enu
from protocol.mavlink import mavlink
from protocol.payloads import VehicleTruth

from .collision import check_collisions
from .downwash import DEFAULT_PARAMS, DownwashParams, accumulate_exposure, downwash_magnitudes
from .dynamics import STEP_S
from .vehicle import VehicleModel
from .world_link import WorldView

log = logging.getLogger(__name__)

UPDATE_DIVIDER = 10  # 250 Hz / 10 = 25 Hz


class TruthLink(Protocol):
    """Where the coupling exchanges truth: the zenoh WorldLink in a vehicle process, an
    in-memory world in the in-process backend."""

    @property
    def available(self) -> bool: ...

    def snapshot(self) -> WorldView: ...

    def publish(self, truth: VehicleTruth) -> None: ...


class WorldCoupling:
    """One vehicle's coupling to the shared world: downwash felt, contacts, truth published."""

    def __init__(
        self,
        link: TruthLink,
        sysid: int,
        home_en: tuple[float, float],
        downwash: DownwashParams = DEFAULT_PARAMS,
    ) -> None:
        self.link = link
        self.sysid = sysid
        self.home_en = home_en
        self.downwash = downwash
        self.downwash_force_n = 0.0
        self.exposure_s = 0.0
        self.collided = False
        self.collisions = 0
        self.last_hit: str | None = None
        self._steps = 0

    def position_enu(self, v: VehicleModel) -> Vec3:
        east, north = self.home_en
        return point_ned_to_enu(v.state.position, (east, north, 0.0))

    def external_force(self, v: VehicleModel) -> Vec3:
        """Force on the vehicle (NED, N): the downwash pushes down, +z."""
        return (0.0, 0.0, self.downwash_force_n)

    def after_step(self, v: VehicleModel) -> None:
        self.exposure_s = accumulate_exposure(
            self.exposure_s, self.downwash_force_n, STEP_S, self.downwash.exposure_threshold_n
        )
        self._steps += 1
        if self._steps % UPDATE_DIVIDER:
            return
        if not self.link.available:
            return
        own = self.position_enu(v)
        view = self.link.snapshot()
        others = view.neighbour_positions()
        if len(others):
            mags = downwash_magnitudes(own, others, view.neighbour_thrusts(), self.downwash)
            self.downwash_force_n = float(np.sum(mags))
        else:
            self.downwash_force_n = 0.0
        self._check_contact(v, own, view)
        self.link.publish(self.truth(v, own))

    def _check_contact(self, v: VehicleModel, own: Vec3, view) -> None:
        radius = v.params["SIM_VEH_RADIUS"]
        others = {n.sysid: n.position for n in view.neighbours}
        hits = check_collisions(
            own, view.obstacles, others, radius, other_radii=view.neighbour_radii()
        )
        touching = bool(hits)
        if touching and not self.collided:
            self.collisions += 1
            self.last_hit = hits[0].label
            crash = v.params["SIM_CRASH_ON_COL"] >= 1 and not v.commander.terminated
            text = f"Collision with {self.last_hit}" + (": motors stopped" if crash else "")
            if crash:
                v.commander.crash(text)
            else:
                v.commander.say(mavlink.MAV_SEVERITY_CRITICAL, text)
            log.warning("vehicle %d: %s at %s", self.sysid, text, np.round(own, 2).tolist())
        self.collided = touching

    def truth(self, v: VehicleModel, own: Vec3) -> VehicleTruth:
        s = v.state
        return VehicleTruth(
            t=v.now,
            sysid=self.sysid,
            position=own,
            velocity=ned_to_enu(s.velocity),
            thrust_n=v.body.params.t_max * sum(s.motors),
            mass_kg=v.body.params.mass,
            radius_m=v.params["SIM_VEH_RADIUS"],
            armed=v.commander.armed,
            downwash_force_n=self.downwash_force_n,
            downwash_exposure_s=self.exposure_s,
            collided=self.collided,
            collisions=self.collisions,
            crashed=v.commander.terminated,
            last_hit=self.last_hit,
        )
