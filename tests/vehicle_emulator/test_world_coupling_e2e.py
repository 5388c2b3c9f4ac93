"""Vehicles in a shared world over zenoh: downwash between them, collisions with obstacles.

Real vehicle processes, a real world process and a real zenoh router on loopback. The test
reads simulation truth (hunt/<arena>/truth/vehicle/*) as a metrics recorder would.
"""

from __future__ import annotations

import itertools
import json
import math
import threading
import time

import pytest
import zenoh

from protocol import keys
from protocol.mavlink import mavlink
from protocol.payloads import VehicleTruth, decode
from protocol.px4 import DEFAULT_ORIGIN, FlightMode, MainMode
from protocol.zenoh_session import open_session
from tests.mavclient import MavClient, SetpointStream, position_target

M = mavlink
SPEED = 4.0
pytestmark = pytest.mark.timeout(150)
_arenas = itertools.count()


class TruthLog:
    """Latest simulation truth per sysid, fed by a zenoh subscriber."""

    def __init__(self, endpoint: str, arena: str) -> None:
        self.session = open_session(connect=[endpoint])
        self.latest: dict[int, VehicleTruth] = {}
        self.cond = threading.Condition()
        self.sub = self.session.declare_subscriber(keys.truth_selector(arena), self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        truth = decode(sample.payload.to_bytes(), VehicleTruth)
        with self.cond:
            self.latest[truth.sysid] = truth
            self.cond.notify_all()

    def wait(self, sysid: int, pred, timeout: float = 20.0) -> VehicleTruth:
        deadline = time.monotonic() + timeout
        with self.cond:
            while True:
                t = self.latest.get(sysid)
                if t is not None and pred(t):
                    return t
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"truth of {sysid} never satisfied the condition: {t}")
                self.cond.wait(left)

    def close(self) -> None:
        self.sub.undeclare()
        self.session.close()


@pytest.fixture
def arena() -> str:
    return f"test-world-vehicles-{next(_arenas)}"


@pytest.fixture
def truth(zenoh_router, arena):
    log = TruthLog(zenoh_router, arena)
    yield log
    log.close()


STATIC_WORLD = {
    "bounds": {"lower": [-10, -10, 0], "upper": [10, 10, 12]},
    "target": {"motion": "static", "position": [0, 0, 8]},
}


def start_world(processes, zenoh_router, arena, tmp_path, world=STATIC_WORLD):
    """The world process: target, obstacles, and the relay of each vehicle's neighbours."""
    path = tmp_path / "world.json"
    path.write_text(json.dumps(world))
    processes.start(
        "-m", "world_emulator.process", "--arena", arena, "--world-file", str(path),
        "--speed", str(SPEED), "--zenoh-connect", zenoh_router, "--log-level", "WARNING",
    )


def start_vehicle(processes, zenoh_router, arena, instance, home):
    processes.vehicle(
        instance, SPEED, home, None, "--arena", arena, "--zenoh-connect", zenoh_router
    )
    return MavClient(14540 + instance, sysid=instance + 1)


def takeoff(c: MavClient, altitude: float) -> None:
    c.wait("HEARTBEAT", 15)
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    nan = math.nan
    assert (
        c.command(M.MAV_CMD_NAV_TAKEOFF, nan, nan, nan, nan, nan, nan, DEFAULT_ORIGIN[2] + altitude)
        == 0
    )
    c.wait("HEARTBEAT", 30, lambda h: h.custom_mode == FlightMode.HOLD and h.base_mode & 128)


def offboard(c: MavClient, target) -> SetpointStream:
    """Start streaming a local-NED position and switch to offboard once the stream is old enough."""
    stream = SetpointStream(c, lambda: position_target(c.sysid, *target, yaw=0.0), 20).__enter__()
    start = c.boot_s()
    c.wait("ATTITUDE", 10, lambda m: m.time_boot_ms / 1000 > start + 1.5)
    assert c.set_mode(MainMode.OFFBOARD) == 0, c.texts
    return stream


def settle(truth: TruthLog, sysid: int, seconds: float) -> VehicleTruth:
    t0 = truth.wait(sysid, lambda t: True).t
    return truth.wait(sysid, lambda t: t.t >= t0 + seconds, timeout=seconds / SPEED * 3 + 10)


def test_downwash_below_a_hovering_vehicle(processes, zenoh_router, arena, truth, tmp_path):
    start_world(processes, zenoh_router, arena, tmp_path)
    upper = start_vehicle(processes, zenoh_router, arena, 0, (0.0, 0.0))
    lower = start_vehicle(processes, zenoh_router, arena, 1, (3.0, 0.0))
    try:
        takeoff(upper, 4.0)
        takeoff(lower, 3.0)
        # Lower vehicle 3 m aside the upper one: no downwash.
        aside = settle(truth, 2, 3.0)
        assert aside.downwash_force_n < 0.01
        alone_thrust = aside.thrust_n
        e0 = aside.downwash_exposure_s
        aside2 = settle(truth, 2, 2.0)
        assert aside2.downwash_exposure_s == e0
        # Fly the lower one straight below the upper one (world (0,0) = its local east -3 m).
        with offboard(lower, (0.0, -3.0, -3.0)):
            below = truth.wait(
                2, lambda t: math.hypot(t.position[0], t.position[1]) < 0.1, timeout=30
            )
            below = settle(truth, 2, 4.0)
            assert below.downwash_force_n > 1.0
            assert below.thrust_n > alone_thrust + 0.8 * below.downwash_force_n
            later = settle(truth, 2, 2.0)
            assert later.downwash_exposure_s >= below.downwash_exposure_s + 1.9
            up = truth.latest[1]
            assert up.downwash_force_n == 0.0  # no upward wash
    finally:
        upper.close()
        lower.close()


def test_cylinder_collision_reported_and_near_pass_is_not(
    processes, zenoh_router, arena, truth, tmp_path
):
    world = {
        "bounds": {"lower": [-10, -10, 0], "upper": [10, 10, 12]},
        "target": {"motion": "static", "position": [0, 0, 8]},
        "obstacles": [
            {"id": "pillar", "kind": "cylinder", "centre": [2.5, 2.5], "radius": 0.5, "height": 10}
        ],
    }
    start_world(processes, zenoh_router, arena, tmp_path, world)
    hit = start_vehicle(processes, zenoh_router, arena, 0, (0.0, 0.0))
    near = start_vehicle(processes, zenoh_router, arena, 1, (0.0, 4.0))
    try:
        takeoff(hit, 2.0)
        takeoff(near, 2.0)
        # near: east along y = 4 (world), i.e. 1.0 m from the cylinder's surface at x = 2.5.
        with offboard(near, (0.0, 5.0, -2.0)):
            # hit: straight into the pillar at (2.5, 2.5) (local north = y, east = x).
            with offboard(hit, (2.5, 2.5, -2.0)):
                crashed = truth.wait(1, lambda t: t.collided or t.crashed, timeout=30)
                assert crashed.last_hit == "obstacle:pillar"
                assert crashed.collisions == 1
                try:
                    text = hit.wait("STATUSTEXT", 10, lambda s: "Collision" in s.text)
                except TimeoutError:
                    raise AssertionError(processes.log(processes.procs[1])) from None
                assert text.text == "Collision with obstacle:pillar: motors stopped", hit.texts
                assert text.severity == M.MAV_SEVERITY_CRITICAL
                # Motors stopped: it falls to the ground and stays disarmed.
                down = truth.wait(1, lambda t: t.position[2] < 0.05, timeout=20)
                assert down.crashed and not down.armed
                passed = truth.wait(2, lambda t: t.position[0] > 4.5, timeout=30)
                assert not passed.collided and passed.collisions == 0
                assert passed.position[1] == pytest.approx(4.0, abs=0.3)
    finally:
        hit.close()
        near.close()


def test_vehicle_flies_without_zenoh_and_says_so_once(processes):
    from protocol.zenoh_session import free_tcp_port

    dead = f"tcp/127.0.0.1:{free_tcp_port()}"  # nobody listens here
    p = processes.vehicle(0, SPEED, None, None, "--arena", "nowhere", "--zenoh-connect", dead)
    c = MavClient(14540, sysid=1)
    try:
        takeoff(c, 2.0)
        lp = c.wait("LOCAL_POSITION_NED", 5)
        assert -lp.z == pytest.approx(2.0, abs=0.3)
    finally:
        c.close()
    log = processes.log(p)
    assert log.count("zenoh unavailable") == 1, log
    assert "flying without downwash and collisions" in log
