"""The shared picture over real zenoh on loopback, with the world as a real process.

The router is hosted in the test process (protocol.zenoh_session.host_router, as the
launcher will); world processes are ``sys.executable -m world_emulator.process`` children,
always killed at the end. Every test uses its own arena.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import os
import queue
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import zenoh

from gcs.picture import Picture, PictureState
from protocol import keys
from protocol.payloads import (
    Obstacle,
    TargetSample,
    VehicleTruth,
    decode,
    encode,
    encode_neighbours,
)
from protocol.zenoh_session import (
    ZenohConfigError,
    ZenohOptions,
    ZenohUnavailable,
    build_config,
    close_quietly,
    free_tcp_port,
    host_router,
    open_session,
)
from vehicle_emulator.world_link import WorldLink
from world_emulator import process as world_process
from world_emulator.neighbours import NeighbourRelay

pytestmark = pytest.mark.timeout(60)

REPO = Path(__file__).resolve().parents[2]
_arenas = itertools.count()

CIRCLE_WORLD = {
    "bounds": {"lower": [-10, -10, 0], "upper": [10, 10, 12]},
    "target": {"id": "0", "motion": "circle", "centre": [0, 0, 8], "radius": 4, "speed": 0.1},
    "obstacles": [
        {"id": "pillar", "kind": "cylinder", "centre": [2.5, 2.5], "radius": 0.5, "height": 10},
        {"id": "crate", "kind": "box", "centre": [-3, 0, 1], "half_extents": [1, 1, 1]},
        {"id": "ball", "kind": "sphere", "centre": [0, -5, 4], "radius": 1},
    ],
}


def wait_for(predicate: Callable[[], object], timeout_s: float, interval_s: float = 0.01):
    """Poll until predicate() is truthy (returns it) or the deadline passes (returns None)."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= deadline:
            return None
        time.sleep(interval_s)


@pytest.fixture(scope="module")
def router() -> Iterator[str]:
    session, endpoint = host_router()
    try:
        yield endpoint
    finally:
        session.close()


@pytest.fixture
def arena() -> str:
    return f"test{os.getpid()}-{next(_arenas)}"


@pytest.fixture
def client(router) -> Iterator[Callable[[], zenoh.Session]]:
    """Open client sessions to the router; all closed at the end."""
    sessions: list[zenoh.Session] = []

    def make() -> zenoh.Session:
        s = open_session(connect=[router])
        sessions.append(s)
        return s

    yield make
    for s in sessions:
        close_quietly(s)


class WorldProcess:
    def __init__(self, endpoint: str, arena: str, world: dict, tmp_path: Path, *extra: str):
        world_file = tmp_path / f"{arena}.json"
        world_file.write_text(json.dumps(world))
        self.stderr_path = tmp_path / f"{arena}.stderr"
        self._stderr = self.stderr_path.open("wb")
        env = dict(os.environ, PYTHONPATH=str(REPO))
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "world_emulator.process",
                "--arena",
                arena,
                "--world-file",
                str(world_file),
                "--zenoh-connect",
                endpoint,
                *extra,
            ],
            cwd=REPO,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=self._stderr,
        )

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def terminate(self, timeout_s: float = 10.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        return self.proc.wait(timeout_s)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(10)

    def cleanup(self) -> None:
        try:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait(10)
        finally:
            self._stderr.close()


@pytest.fixture
def start_world(router, tmp_path) -> Iterator[Callable[..., WorldProcess]]:
    procs: list[WorldProcess] = []

    def start(arena: str, world: dict = CIRCLE_WORLD, *extra: str) -> WorldProcess:
        p = WorldProcess(router, arena, world, tmp_path, *extra)
        procs.append(p)
        return p

    yield start
    for p in procs:
        p.cleanup()


def _collector(session: zenoh.Session, key: str, with_time: bool = False):
    q: queue.Queue = queue.Queue()
    if with_time:
        sub = session.declare_subscriber(
            key, lambda s: q.put((time.monotonic(), s.payload.to_bytes()))
        )
    else:
        sub = session.declare_subscriber(key, lambda s: q.put(s.payload.to_bytes()))
    return q, sub


# --- 1. the circle target --------------------------------------------------------------------


def test_circle_target_positions_within_1cm_and_right_speed(client, start_world, arena):
    session = client()
    samples_q, _sub = _collector(session, keys.target_key(arena, "0"), with_time=True)
    world = start_world(arena, CIRCLE_WORLD, "--speed", "5")
    samples: list[TargetSample] = []
    received: list[float] = []
    deadline = time.monotonic() + 20
    while len(samples) < 60 and time.monotonic() < deadline:
        try:
            wall, payload = samples_q.get(timeout=0.5)
        except queue.Empty:
            assert world.proc.poll() is None, world.stderr()
            continue
        samples.append(decode(payload, TargetSample))
        received.append(wall)
    assert len(samples) >= 60, world.stderr()

    radius, speed, centre = 4.0, 0.1, (0.0, 0.0, 8.0)
    for s in samples:
        angle = speed / radius * s.t  # phase 0, counter-clockwise
        expected = (centre[0] + radius * math.cos(angle), centre[1] + radius * math.sin(angle), 8)
        assert math.dist(s.position, expected) < 0.01
        assert math.hypot(s.position[0], s.position[1]) == pytest.approx(radius, abs=0.01)
        assert math.hypot(*s.velocity) == pytest.approx(speed, rel=1e-6)
        assert s.position[0] * s.velocity[0] + s.position[1] * s.velocity[1] == pytest.approx(
            0.0, abs=1e-9
        )
    # 20 Hz in simulation time, and the right speed along the path
    steps = np.diff([s.t for s in samples]) / 0.05
    assert np.all(steps >= 1 - 1e-6) and np.allclose(steps, np.round(steps), atol=1e-6)
    first, last = samples[0], samples[-1]
    angle = math.atan2(last.position[1], last.position[0]) - math.atan2(
        first.position[1], first.position[0]
    )
    assert radius * angle / (last.t - first.t) == pytest.approx(speed, rel=1e-3)
    # paced by the speed factor: simulation time runs 5x faster than wall time
    pace = (last.t - first.t) / (received[-1] - received[0])
    assert 5 * 0.7 < pace < 5 * 1.3


# --- 4. late joiners -------------------------------------------------------------------------


def test_late_joiner_gets_the_obstacles_from_the_queryable(client, start_world, arena):
    # obstacles republished only every 1000 s: only the queryable can deliver them now
    world = start_world(arena, CIRCLE_WORLD, "--obstacle-period", "1000")
    first = Picture(client(), arena)
    assert first.wait_until(lambda s: s.target() is not None and s.world_alive, 20), world.stderr()
    wanted = {o["id"] for o in CIRCLE_WORLD["obstacles"]}

    late = Picture(client(), arena)
    snap = late.wait_until(lambda s: {v.id for v in s.obstacles} == wanted, 10.0)
    assert snap is not None, f"late joiner had {late.snapshot().obstacles} after 10 s"
    assert late.state.from_query == len(wanted)
    pillar = snap.obstacle("pillar").obstacle
    assert pillar == Obstacle.cylinder("pillar", 2.5, 2.5, 0.5, 10.0, t=pillar.t)

    link = WorldLink(client(), arena, sysid=1)
    got = wait_for(lambda: {o.id for o in link.snapshot().obstacles} == wanted, 1.0)
    assert got, link.snapshot()
    link.close()
    late.close()
    # SIGTERM: a clean exit, and its liveliness token goes away
    assert world.terminate() == 0, world.stderr()
    assert first.wait_until(lambda s: not s.world_alive, 2.0) is not None
    assert "world stopped" in world.stderr()
    first.close()


# --- 5. malformed payloads -------------------------------------------------------------------

GARBAGE = [
    b"",
    b"\xff\xfe\x00",
    b"not json",
    b"[1, 2, 3]",
    b'{"schema": "someone-else/target", "v": 1}',
    b'{"schema": "uav-hunt/target", "v": 99, "t": 1, "id": "0", "position": [0, 0, 0], '
    b'"velocity": [0, 0, 0]}',
    b'{"schema": "uav-hunt/obstacle", "v": 1, "t": 0, "id": "pillar", "kind": "sphere", '
    b'"centre": [0, 0, 0], "radius": -1, "velocity": [0, 0, 0]}',
    b'{"schema": "uav-hunt/vehicle-truth", "v": 1, "t": 0, "sysid": 1}',
]


def test_malformed_payloads_are_ignored_and_the_last_good_value_kept(client, arena, caplog):
    publisher, reader = client(), client()
    picture = Picture(reader, arena)
    relay = NeighbourRelay(client(), arena)  # the world process's relay, run here
    link = WorldLink(client(), arena, sysid=2)
    target = TargetSample(1.5, "0", (1.0, 2.0, 3.0), (0.1, 0.0, 0.0))
    pillar = Obstacle.cylinder("pillar", 2.5, 2.5, 0.5, 10.0)
    truth = VehicleTruth(1.5, 1, (0.0, 0.0, 2.0), armed=True, thrust_n=9.8)
    below = VehicleTruth(1.5, 2, (0.0, 0.0, 1.0))  # the link's own vehicle, under sysid 1
    truth_key, near_key = keys.truth_key(arena, 1), keys.near_key(arena, 2)
    good = {
        keys.target_key(arena, "0"): encode(target),
        keys.obstacle_key(arena, "pillar"): encode(pillar),
        truth_key: encode(truth),
    }

    def all_good() -> bool:
        for key, payload in good.items():
            publisher.put(key, payload)
        link.publish(below)
        relay.tick(1.5)
        s = picture.snapshot()
        return bool(s.target() and s.obstacle("pillar") and link.snapshot().neighbours)

    assert wait_for(all_good, 5.0, interval_s=0.05)
    caplog.set_level(logging.WARNING)

    # Relay and link decode only a key's newest sample when they drain (a superseded one is
    # never looked at), so each bad sample is drained before the next is sent.
    def rejected_by(reader_, key: str, payload: bytes) -> bool:
        before = reader_.rejected
        publisher.put(key, payload)

        def counted() -> bool:
            relay.tick(2.0) if reader_ is relay else link.snapshot()
            return reader_.rejected > before

        return bool(wait_for(counted, 5.0))

    for key in good:
        for junk in GARBAGE:
            if key == truth_key:
                assert rejected_by(relay, key, junk), junk
            else:
                publisher.put(key, junk)
    # a payload whose id disagrees with its key is rejected too
    publisher.put(keys.target_key(arena, "0"), encode(TargetSample(2.0, "other", (9, 9, 9))))
    assert rejected_by(relay, truth_key, encode(VehicleTruth(2.0, 5, (9, 9, 9))))
    # a rogue relay to the link: junk, another vehicle's list, the vehicle listed as its own
    # neighbour
    rogue = [
        *GARBAGE,
        encode_neighbours(2.0, 3, [encode(truth)]),
        encode_neighbours(2.0, 2, [encode(below)]),
        encode_neighbours(2.0, 2, [encode(truth), encode(truth)]),
    ]
    # The relay's last lists may still be on their way to the link, which decodes only the
    # newest it has queued: one arriving after a junk sample would hide it (seen under load).
    # Barrier: a newer truth, relayed once and seen by the link; zenoh keeps one publisher's
    # samples on one key in order, so nothing older from the relay can come after it.
    marker = VehicleTruth(1.9, 1, (0.0, 0.0, 2.0), armed=True, thrust_n=9.8)

    def relayed() -> bool:
        publisher.put(truth_key, encode(marker))
        link.publish(below)  # the relay serves only vehicles heard within its timeout
        relay.tick(2.0)
        return bool(wait_for(lambda: link.snapshot().neighbours == (marker,), 1.0))

    assert wait_for(relayed, 10.0)
    for junk in rogue:
        assert rejected_by(link, near_key, junk), junk
    assert link.rejected == len(rogue) + len(GARBAGE)  # and the bad obstacles

    # The same good target sample heard again (all_good repeats it) is refused as not
    # newer, and counted apart: the malformed ones are the rest.
    expected = 2 * len(GARBAGE) + 1
    snap = picture.wait_until(
        lambda s: s.rejected - picture.state.implausible >= expected, 5.0
    )
    assert snap is not None, picture.rejected
    assert snap.rejected - picture.state.implausible == expected
    assert snap.target().sample == target
    assert snap.obstacle("pillar").obstacle == pillar
    assert relay.rejected == len(GARBAGE) + 1
    relay.tick(2.5)  # the relay kept the last good truth, and the link takes it again
    assert wait_for(lambda: link.snapshot().neighbours == (marker,), 5.0)
    assert link.snapshot().obstacles == (pillar,)
    warned = {r.getMessage().split(":")[0] for r in caplog.records if r.levelno == logging.WARNING}
    assert {f"ignoring payload on {k}" for k in (*good, near_key)} <= warned
    # rate-limited: one warning per key, not one per bad payload
    picture_warnings = [
        r for r in caplog.records if r.name == "gcs.picture" and r.levelno == logging.WARNING
    ]
    assert len(picture_warnings) == 2
    link.close()
    relay.close()
    picture.close()


def test_world_process_survives_malformed_truth_and_flees_real_hunters(client, start_world, arena):
    evasive = {
        "bounds": {"lower": [-10, -10, 0.5], "upper": [10, 10, 12]},
        "target": {"motion": "evasive", "start": [0, 0, 5], "max_speed": 2.0},
    }
    session = client()
    samples_q, _sub = _collector(session, keys.target_key(arena, "0"))
    world = start_world(arena, evasive, "--speed", "2")
    assert samples_q.get(timeout=20), world.stderr()
    truth_key = keys.truth_key(arena, 1)
    for junk in GARBAGE:
        session.put(truth_key, junk)
    assert wait_for(lambda: "ignoring payload on" in world.stderr(), 5.0), world.stderr()

    # a hunter just west of the target: the target flees east at max speed
    def fled():
        session.put(truth_key, encode(VehicleTruth(0.0, 1, (-1.0, 0.0, 5.0))))
        try:
            while True:
                s = decode(samples_q.get(timeout=0.2), TargetSample)
                if s.velocity[0] > 1.9:
                    return s
        except queue.Empty:
            return None

    sample = wait_for(fled, 10.0)
    assert sample is not None, world.stderr()
    assert math.hypot(*sample.velocity) == pytest.approx(2.0, rel=1e-6)
    assert world.proc.poll() is None


def test_picture_state_rejects_foreign_keys_and_arenas():
    state = PictureState("lab")
    assert not state.ingest("hunt/other/target/0", encode(TargetSample(0, "0", (0, 0, 0))))
    assert not state.ingest("elsewhere/x", b"{}")
    assert not state.ingest("hunt/lab/truth/vehicle/1", b"{}")
    assert state.ingest("hunt/lab/target/0", encode(TargetSample(0, "0", (0, 0, 0))))
    assert state.rejected == 3
    assert state.ingest("hunt/lab/target/0", None, deleted=True)
    assert state.snapshot().target() is None


# --- 6. staleness ----------------------------------------------------------------------------


def test_killing_the_world_makes_the_picture_stale_within_the_threshold(client, start_world, arena):
    world = start_world(arena, CIRCLE_WORLD)
    picture = Picture(client(), arena, stale_after_s=0.5)
    snap = picture.wait_until(
        lambda s: not s.is_stale and s.world_alive and len(s.obstacles) == 3, 20
    )
    assert snap is not None, world.stderr()
    assert snap.stale_reason is None
    # fresh while the world runs (20 Hz sim = 0.05 s)
    assert picture.wait_until(lambda s: s.target().age_s < 0.2, 1.0) is not None

    world.kill()
    killed = time.monotonic()
    stale = picture.wait_until(lambda s: s.is_stale, 2.0)
    took = time.monotonic() - killed
    assert stale is not None
    assert took <= 0.5 + 0.15, took  # the threshold, plus scheduling slack
    assert "stale after 0.5 s" in stale.stale_reason
    assert picture.wait_until(lambda s: not s.world_alive, 2.0) is not None
    # the last good values are still there, marked stale; the obstacles are kept
    assert stale.target().sample.id == "0" and len(stale.obstacles) == 3
    picture.close()


def test_staleness_scales_with_the_speed_factor():
    now = [100.0]
    state = PictureState("lab", speed_factor=10.0, clock=lambda: now[0])
    state.ingest("hunt/lab/target/0", encode(TargetSample(3.0, "0", (0, 0, 0), (1, 0, 0))))
    now[0] += 0.04  # 0.4 s of simulation time
    view = state.snapshot().target()
    assert view.age_s == pytest.approx(0.4) and not view.stale
    assert view.estimate() == pytest.approx((0.4, 0.0, 0.0))
    now[0] += 0.02
    assert state.snapshot().is_stale


# --- sessions, links, command line -----------------------------------------------------------


def test_session_options_stay_on_explicit_endpoints(tmp_path):
    config = build_config(connect=["tcp/127.0.0.1:7000"])
    assert json.loads(config.get_json("mode")) == "client"
    assert json.loads(config.get_json("listen/endpoints")) == []
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False
    assert json.loads(config.get_json("scouting/gossip/enabled")) is False
    peer = build_config(listen=["tcp/127.0.0.1:7001"])
    assert json.loads(peer.get_json("mode")) == "peer"
    assert json.loads(peer.get_json("listen/endpoints")) == ["tcp/127.0.0.1:7001"]
    bare = build_config()
    assert json.loads(bare.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7447"]

    good = tmp_path / "z.json5"
    good.write_text("{mode: 'client', connect: {endpoints: ['tcp/127.0.0.1:7002']}}")
    from_file = build_config(config_file=good)
    assert json.loads(from_file.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7002"]
    assert json.loads(from_file.get_json("scouting/multicast/enabled")) is False
    bad = tmp_path / "bad.json5"
    bad.write_text("{mode: ")
    for path in (bad, tmp_path / "missing.json5"):
        with pytest.raises(ZenohConfigError, match=str(path)):
            build_config(config_file=path)


def test_dead_router_fails_fast_with_a_clear_error():
    t0 = time.monotonic()
    with pytest.raises(ZenohUnavailable, match="did not open"):
        open_session(connect=[f"tcp/127.0.0.1:{free_tcp_port()}"])
    assert time.monotonic() - t0 < 5.0


def test_vehicle_link_without_zenoh_is_inert_and_says_so_once(caplog):
    caplog.set_level(logging.WARNING)
    dead = ZenohOptions(connect=(f"tcp/127.0.0.1:{free_tcp_port()}",))
    link = WorldLink.open(dead, "lab", 3)
    assert not link.available
    link.publish(VehicleTruth(0.0, 3, (0, 0, 0)))
    link.publish(VehicleTruth(0.1, 3, (0, 0, 0)))
    view = link.snapshot()
    assert not view.available and view.neighbours == () and view.obstacles == ()
    assert view.neighbour_positions().shape == (0, 3)
    warnings = [r for r in caplog.records if "zenoh unavailable" in r.getMessage()]
    assert len(warnings) == 1
    link.close()


def test_vehicle_links_see_each_other_through_the_relay_but_not_themselves(client, arena):
    relay = NeighbourRelay(client(), arena)
    a = WorldLink(client(), arena, 1, neighbour_timeout_s=0.3)
    b = WorldLink(client(), arena, 2, neighbour_timeout_s=0.3)
    far = WorldLink(client(), arena, 3, neighbour_timeout_s=0.3)
    truth_a = VehicleTruth(1.0, 1, (0.0, 0.0, 3.0), thrust_n=9.8, armed=True)
    truth_b = VehicleTruth(1.0, 2, (0.0, 0.0, 2.0), thrust_n=9.8, armed=True)
    truth_far = VehicleTruth(1.0, 3, (9.0, 0.0, 3.0), thrust_n=9.8, armed=True)

    def exchanged() -> bool:
        a.publish(truth_a)
        b.publish(truth_b)
        far.publish(truth_far)
        relay.tick(1.0)
        return bool(a.snapshot().neighbours and b.snapshot().neighbours)

    assert wait_for(exchanged, 5.0, interval_s=0.05)
    assert a.snapshot().neighbours == (truth_b,)  # contact reach: 1 m apart
    assert b.snapshot().neighbours == (truth_a,)
    assert far.snapshot().neighbours == ()  # 9 m away from both: nobody near
    assert set(relay.fresh()) == {1, 2, 3}
    np.testing.assert_array_equal(b.snapshot().neighbour_positions(), [[0.0, 0.0, 3.0]])
    np.testing.assert_array_equal(b.snapshot().neighbour_thrusts(), [9.8])
    with pytest.raises(ValueError):
        a.publish(truth_b)
    # with no relay heard for the timeout, the neighbours are dropped
    assert wait_for(lambda: not b.snapshot().neighbours, 2.0)
    for link in (a, b, far):
        link.close()
    relay.close()


def test_world_command_line_errors_exit_2_with_one_message(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(
        '{"target": {"motion": "circle", "centre": [0, 0, 8], "radius": -4, "speed": 1}}'
    )
    assert world_process.main(["--world-file", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0] and "target.radius" in err[0]

    assert world_process.main(["--world-file", str(tmp_path / "missing.json")]) == 2
    assert "missing.json" in capsys.readouterr().err

    notjson = tmp_path / "notjson.json"
    notjson.write_text("{")
    assert world_process.main(["--world-file", str(notjson)]) == 2
    assert "not valid JSON" in capsys.readouterr().err

    assert world_process.main(["--arena", "a/b"]) == 2
    assert "--arena" in capsys.readouterr().err
    assert world_process.main(["--speed", "0"]) == 2
    assert "--speed" in capsys.readouterr().err

    dead = f"tcp/127.0.0.1:{free_tcp_port()}"
    assert world_process.main(["--zenoh-connect", dead]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and dead in err[0]
