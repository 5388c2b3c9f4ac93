"""The ground station's state payloads: round trips, and bad input rejected with PayloadError
(never another exception)."""

from __future__ import annotations

import json

import pytest

from protocol import keys
from protocol.gcs_state import (
    FleetStatus,
    GcsEvent,
    GcsEvents,
    GcsPlan,
    GcsStatus,
    MoveTarget,
    VehicleStatus,
    decode_gcs,
    encode_gcs,
    encode_move_target,
)
from protocol.payloads import MAX_PAYLOAD_BYTES, Obstacle, PayloadError, TargetSample, encode

STATUS = GcsStatus(
    t=12.5, phase="hunt", strategy="pso", control="position", scenario="fig5", arena="fig5",
    elapsed_s=3.25, within=3, hunters=4, capture_radius=0.3, hold_s=0.5, path_m=12.125,
    min_separation_m=1.5, picture_age_s=0.05, picture_stale=False, target=(4.0, 0.0, 8.0),
)
ROW = VehicleStatus(
    sysid=2, linked=True, heartbeat_age_s=0.4, mode="Offboard", armed=True, landed="in_air",
    position=(1.0, 2.0, 3.0), velocity=(0.1, 0.0, -0.2), battery=0.75, vertex=(1.5, 2.0, 3.0),
    vertex_distance=0.5, downwash_s=0.2, warnings=("collision x1",), in_air=True, speed=0.25,
)
NEVER_SEEN = VehicleStatus(1, False, None, "-", False, "undefined")
FLEET = FleetStatus(12.5, (ROW, NEVER_SEEN))
PLAN = GcsPlan(
    t=12.5, lower=(-10.0, -10.0, 0.0), upper=(10.0, 10.0, 12.0),
    obstacles=(Obstacle.cylinder("p", 1.0, 2.0, 0.5, 10.0),
               Obstacle.sphere("s", (0.0, 5.0, 4.0), 1.0, velocity=(0.5, 0.0, 0.0), t=3.0)),
    vertices={1: (4.0, 1.0, 8.0), 2: (4.0, -1.0, 8.0)},
    paths={1: ((0.0, 0.0, 2.0), (2.0, 0.5, 5.0), (4.0, 1.0, 8.0))},
)
EVENTS = GcsEvents((GcsEvent(0, 1.0, "   1.00  phase idle -> takeoff", "phase"),
                    GcsEvent(1, 2.5, "   2.50  v1  [INFO] Takeoff detected")))
ALL = [STATUS, GcsStatus(0.0, "idle", "pso", "position"), FLEET, FleetStatus(0.0), PLAN,
       GcsPlan(0.0, (0, 0, 0), (1, 1, 1)), EVENTS, GcsEvents(())]


@pytest.mark.parametrize("value", ALL, ids=lambda v: type(v).__name__)
def test_round_trip_is_exact(value):
    data = encode_gcs(value)
    assert decode_gcs(data, type(value)) == value
    assert decode_gcs(data.decode(), type(value)) == value
    d = json.loads(data)
    assert d["schema"] == type(value).SCHEMA and d["v"] == 1


def test_fleet_rows_sorted_and_sysids_unique():
    assert FLEET.sysids == (1, 2)
    with pytest.raises(PayloadError, match="twice"):
        FleetStatus(0.0, (ROW, ROW))


def test_plan_points_are_rounded_to_millimetres():
    plan = GcsPlan(0.0, (0, 0, 0), (1, 1, 1), paths={3: ((0.12345678, 0.0, 1.0),)})
    assert decode_gcs(encode_gcs(plan), GcsPlan).paths[3] == ((0.123, 0.0, 1.0),)


def _mutate(value, **changes) -> bytes:
    d = value.to_dict()
    d.update(changes)
    return json.dumps(d).encode()


BAD = [
    (b"\xff\xfe", "UTF-8"),
    (b"{not json", "JSON"),
    (b"[1, 2]", "object"),
    (b'{"t": NaN}', "non-finite|schema"),
    (json.dumps({"schema": "uav-hunt/gcs-status", "v": 2}).encode(), "version"),
    (json.dumps({"schema": "foreign/thing", "v": 1}).encode(), "schema"),
    (_mutate(STATUS, phase="dancing"), "phase"),
    (_mutate(STATUS, t=-1.0), "t"),
    (_mutate(STATUS, within="3"), "within"),
    (_mutate(STATUS, picture_stale=1), "picture_stale"),
    (_mutate(STATUS, target=[1.0, 2.0]), "target"),
    (_mutate(STATUS, strategy="x" * 1000), "strategy"),
    (_mutate(STATUS, phase=None), "phase"),
    (json.dumps({k: v for k, v in STATUS.to_dict().items() if k != "phase"}).encode(), "phase"),
    (_mutate(FLEET, vehicles={"1": {}}), "vehicles"),
    (_mutate(FLEET, vehicles=[{"sysid": 0}]), "sysid|missing"),
    (_mutate(FLEET, vehicles=[{**ROW.to_dict(), "sysid": 300}]), "sysid"),
    (_mutate(FLEET, vehicles=[{**ROW.to_dict(), "battery": 1.5}]), "battery"),
    (_mutate(FLEET, vehicles=[{**ROW.to_dict(), "armed": "yes"}]), "armed"),
    (_mutate(FLEET, vehicles=[{**ROW.to_dict(), "warnings": "link lost"}]), "warnings"),
    (_mutate(FLEET, vehicles=[ROW.to_dict(), ROW.to_dict()]), "twice"),
    (_mutate(FLEET, vehicles=[7]), "object"),
    (_mutate(PLAN, lower=[0, 0, 20]), "below"),
    (_mutate(PLAN, vertices=[{"sysid": 1, "p": [1, 2]}]), "vertices"),
    (_mutate(PLAN, vertices=[{"sysid": 1, "p": [1, 2, 3]}, {"sysid": 1, "p": [1, 2, 3]}]),
     "twice"),
    (_mutate(PLAN, paths=[{"sysid": 1, "points": [[0, 0]]}]), "paths"),
    (_mutate(PLAN, paths=[{"sysid": 1, "points": [[0, 0, 0]] * 1000}]), "more than"),
    (_mutate(PLAN, obstacles=[{"id": "a", "kind": "cone"}]), "kind"),
    (_mutate(PLAN, obstacles="none"), "obstacles"),
    (_mutate(EVENTS, events=[{"seq": -1, "t": 0, "text": "x"}]), "seq"),
    (_mutate(EVENTS, events=[{"seq": 0, "t": 0, "text": "x", "level": "loud"}]), "level"),
    (_mutate(EVENTS, events=[{"seq": 0, "t": 0}]), "text"),
    (b" " * (MAX_PAYLOAD_BYTES + 1), "exceeds"),
]


@pytest.mark.parametrize(("data", "match"), BAD, ids=range(len(BAD)))
def test_bad_payloads_are_rejected(data, match):
    # status is the target type for the header checks; the others decode as their own type
    schema = json.loads(data).get("schema") if data.startswith(b"{\"") else None
    expected = {c.SCHEMA: c for c in (GcsStatus, FleetStatus, GcsPlan, GcsEvents)}.get(
        schema, GcsStatus)
    with pytest.raises(PayloadError, match=match):
        decode_gcs(data, expected)


@pytest.mark.parametrize("other", [encode(TargetSample(1.0, "0", (0, 0, 0))),
                                   encode_move_target(MoveTarget((1, 2, 3))),
                                   encode_gcs(FLEET)])
def test_foreign_schemas_are_rejected(other):
    with pytest.raises(PayloadError, match="schema"):
        decode_gcs(other, GcsStatus)


def test_decode_rejects_non_bytes():
    with pytest.raises(PayloadError):
        decode_gcs(12, GcsStatus)  # type: ignore[arg-type]


def test_construction_checks_values():
    with pytest.raises(PayloadError):
        VehicleStatus(1, True, -1.0, "Hold", False, "on_ground")
    with pytest.raises(PayloadError):
        GcsStatus(0.0, "hunt", "pso", "position", elapsed_s=float("nan"))
    with pytest.raises(PayloadError):
        GcsEvent(0, 0.0, "x", "loud")


def test_an_oversized_payload_is_refused_when_encoding():
    huge = GcsEvents(tuple(GcsEvent(i, 0.0, "x" * 400) for i in range(200)))
    with pytest.raises(PayloadError, match="larger than"):
        encode_gcs(huge)


def test_keys():
    assert keys.gcs_key("lab", keys.GCS_STATUS) == "hunt/lab/gcs/status"
    assert keys.gcs_key("lab", "events") == "hunt/lab/gcs/events"
    assert keys.gcs_selector("lab") == "hunt/lab/gcs/*"
    assert keys.gcs_alive_key("lab", 1234) == "hunt/lab/alive/gcs/1234"
    assert keys.parse_key("hunt/lab/gcs/plan") == keys.ParsedKey("lab", "gcs", "plan")
    assert keys.parse_key("hunt/lab/gcs/other") is None
    assert keys.parse_key("hunt/lab/alive/gcs/7") == keys.ParsedKey("lab", "alive", "7", "gcs")
    with pytest.raises(keys.InvalidName):
        keys.gcs_key("lab", "secrets")
    with pytest.raises(keys.InvalidName):
        keys.gcs_key("a/b", "status")
