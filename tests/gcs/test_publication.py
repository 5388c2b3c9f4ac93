"""StatePublisher on a real zenoh router (127.0.0.1): bounded rates, phase changes at once,
the liveliness token, late joiners answered by its queryable."""

from __future__ import annotations

import queue
import threading

import pytest
import zenoh

from gcs.publication import StatePublisher
from protocol import keys
from protocol.gcs_state import FleetStatus, GcsEvents, GcsPlan, GcsStatus, VehicleStatus, decode_gcs
from protocol.zenoh_session import close_quietly, open_session

ARENA = "pubtest"
TYPES = {"status": GcsStatus, "vehicles": FleetStatus, "plan": GcsPlan, "events": GcsEvents}


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def sessions(zenoh_router):
    a = open_session(connect=[zenoh_router])
    b = open_session(connect=[zenoh_router])
    try:
        yield a, b
    finally:
        close_quietly(a)
        close_quietly(b)


def _status(t: float, phase: str = "hunt") -> GcsStatus:
    return GcsStatus(t, phase, "pso", "position", arena=ARENA)


FLEET = FleetStatus(1.0, (VehicleStatus(1, True, 0.2, "Offboard", True, "in_air"),))
PLAN = GcsPlan(1.0, (0, 0, 0), (10, 10, 10), vertices={1: (1.0, 2.0, 3.0)})


def _collect(session, arena=ARENA, publisher=None):
    """A subscriber on ``session`` to the GCS state; with ``publisher`` (the other session),
    returned once its declaration has reached that session through the router."""
    got: queue.Queue = queue.Queue()

    def on(sample: zenoh.Sample) -> None:
        part = str(sample.key_expr).rsplit("/", 1)[1]
        got.put((part, decode_gcs(sample.payload.to_bytes(), TYPES[part])))

    sub = session.declare_subscriber(keys.gcs_selector(arena), on)
    if publisher is not None:
        _routed(session, publisher)
    return got, sub


def _routed(subscriber_session, publisher_session, timeout: float = 10.0) -> None:
    """Until a probe put on ``publisher_session`` reaches ``subscriber_session``. The router
    forwards one session's declarations in order, so the subscriptions declared before the
    probe's reach the publisher first: its first sample is not lost to a route not yet
    made (under load the first status went unheard for 5 s)."""
    heard = threading.Event()
    probe = f"test/{ARENA}/probe"
    sub = subscriber_session.declare_subscriber(probe, lambda _s: heard.set())
    try:
        for _ in range(int(timeout / 0.05)):
            publisher_session.put(probe, b"?")
            if heard.wait(0.05):
                return
        raise AssertionError("the subscription did not reach the publisher")
    finally:
        sub.undeclare()


def _until(got: queue.Queue, part: str, timeout: float = 5.0):
    while True:
        p, value = got.get(timeout=timeout)
        if p == part:
            return value


def test_rates_phase_changes_and_events(sessions):
    a, b = sessions
    got, sub = _collect(b, publisher=a)
    clock = Clock()
    pub = StatePublisher(a, ARENA, "t1", clock=clock)
    try:
        pub.publish(_status(1.0), FLEET, PLAN)
        assert _until(got, "status") == _status(1.0)
        assert _until(got, "plan") == PLAN
        # within the period: nothing more, unless the phase changes
        clock.t += 0.05
        assert not pub.due()
        pub.publish(_status(1.1), FLEET, PLAN)
        pub.publish(_status(1.2, "captured"), FLEET, PLAN)
        assert _until(got, "status").phase == "captured"
        assert pub.counts["status"] == 2 and pub.counts["plan"] == 1  # the plan did not change
        clock.t += 0.25
        assert pub.due()
        pub.publish(_status(1.5, "captured"), FLEET, PLAN)
        assert pub.counts["status"] == 3 and pub.counts["plan"] == 1
        clock.t += 2.5  # the plan's refresh for late joiners
        pub.publish(_status(2.0, "captured"), FLEET, PLAN)
        assert pub.counts["plan"] == 2
        pub.event(2.0, "hello", "ok")
        pub.publish(events=[(2.1, "a", "info"), (2.2, "b", "warning")])
        seqs = []
        while len(seqs) < 3:
            seqs += [e.seq for e in _until(got, "events").events]
        assert seqs == [0, 1, 2]
    finally:
        pub.close()
        sub.undeclare()


def test_token_and_late_joiner(sessions):
    a, b = sessions
    alive: queue.Queue = queue.Queue()
    tok = b.liveliness().declare_subscriber(
        keys.alive_selector(ARENA, keys.ROLE_GCS),
        lambda s: alive.put((str(s.key_expr), s.kind == zenoh.SampleKind.PUT)), history=True)
    pub = StatePublisher(a, ARENA, "t2")
    try:
        assert alive.get(timeout=5) == (keys.gcs_alive_key(ARENA, "t2"), True)
        pub.publish(_status(3.0), FLEET, PLAN, events=[(3.0, "before you came", "info")])
        # a watcher that joins now asks the queryable for what it missed
        replies = {str(r.ok.key_expr).rsplit("/", 1)[1]: r.ok.payload.to_bytes()
                   for r in b.get(keys.gcs_selector(ARENA), timeout=5) if r.ok is not None}
        assert decode_gcs(replies["status"], GcsStatus) == _status(3.0)
        assert decode_gcs(replies["vehicles"], FleetStatus) == FLEET
        assert decode_gcs(replies["plan"], GcsPlan) == PLAN
        assert [e.text for e in decode_gcs(replies["events"], GcsEvents).events] == [
            "before you came"]
    finally:
        pub.close()
    assert alive.get(timeout=5) == (keys.gcs_alive_key(ARENA, "t2"), False)
    pub.publish(_status(4.0))  # closed: nothing, and no exception
    tok.undeclare()


def test_thread_safe_events(sessions):
    a, b = sessions
    got, sub = _collect(b, publisher=a)
    pub = StatePublisher(a, ARENA, "t3")
    try:
        def say(k: int) -> None:
            for i in range(50):
                pub.event(float(i), f"{k}:{i}")

        threads = [threading.Thread(target=say, args=(k,)) for k in range(4)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        seqs: list[int] = []
        while len(seqs) < 200:
            seqs += [e.seq for e in _until(got, "events").events]
        assert sorted(seqs) == list(range(200))
    finally:
        pub.close()
        sub.undeclare()


def test_a_plan_too_large_is_thinned_not_dropped(sessions):
    a, b = sessions
    got, sub = _collect(b, publisher=a)
    pub = StatePublisher(a, ARENA, "t4")
    paths = {s: tuple((i * 0.001 + s, 1.234, 5.678) for i in range(256)) for s in range(1, 65)}
    try:
        pub.publish(plan=GcsPlan(0.0, (0, 0, 0), (100, 100, 100), paths=paths))
        plan = _until(got, "plan")
        assert set(plan.paths) == set(paths)
        assert 2 <= len(plan.paths[1]) < 256
    finally:
        pub.close()
        sub.undeclare()
