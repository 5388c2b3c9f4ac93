"""Payload schema: round trips, and every kind of bad input rejected with PayloadError."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from protocol import keys
from protocol.payloads import (
    VERSION,
    Obstacle,
    PayloadError,
    TargetSample,
    VehicleTruth,
    decode,
    encode,
)

TARGET = TargetSample(12.35, "0", (4.0, 0.0, 8.0), (0.0, 0.1, 0.0))
CYLINDER = Obstacle.cylinder("pillar", 2.5, 2.5, radius=0.5, height=10.0)
SPHERE = Obstacle.sphere("ball", (0.0, 5.0, 4.0), 1.0, velocity=(0.5, 0.0, 0.0), t=3.0)
BOX = Obstacle.box("crate", (-3.0, 0.0, 1.0), (1.0, 0.5, 1.0))
TRUTH = VehicleTruth(
    t=7.5,
    sysid=3,
    position=(1.0, 2.0, 3.0),
    velocity=(0.1, 0.0, -0.2),
    attitude=(1.0, 0.0, 0.0, 0.0),
    thrust_n=9.81,
    armed=True,
    downwash_force_n=1.2,
    downwash_exposure_s=0.4,
    collided=True,
    collisions=2,
    crashed=True,
    last_hit="obstacle:pillar",
)
ALL = [TARGET, CYLINDER, SPHERE, BOX, TRUTH, VehicleTruth(0.0, 1, (0, 0, 0))]


@pytest.mark.parametrize("value", ALL, ids=lambda v: type(v).__name__)
def test_round_trip_is_exact(value):
    data = encode(value)
    assert isinstance(data, bytes)
    assert decode(data) == value
    assert decode(data, type(value)) == value
    assert decode(data.decode()) == value
    d = json.loads(data)
    assert d["schema"].startswith("uav-hunt/") and d["v"] == VERSION


def test_target_json_shape():
    assert json.loads(encode(TARGET)) == {
        "schema": "uav-hunt/target",
        "v": 1,
        "t": 12.35,
        "id": "0",
        "position": [4.0, 0.0, 8.0],
        "velocity": [0.0, 0.1, 0.0],
    }


def test_obstacle_json_carries_only_its_kind_sizes():
    c = json.loads(encode(CYLINDER))
    assert c["kind"] == "cylinder" and c["centre"] == [2.5, 2.5, 0.0]
    assert c["radius"] == 0.5 and c["height"] == 10.0 and "half_extents" not in c
    b = json.loads(encode(BOX))
    assert b["half_extents"] == [1.0, 0.5, 1.0] and "radius" not in b


def test_numpy_inputs_become_plain_floats():
    s = TargetSample(np.float64(1.0), "t1", np.array([1, 2, 3]), np.zeros(3))
    assert s.position == (1.0, 2.0, 3.0) and all(type(x) is float for x in s.position)
    v = VehicleTruth(1.0, np.int64(2), np.ones(3), armed=np.bool_(True), collisions=np.int32(1))
    assert decode(encode(v)) == v


def test_obstacle_geometry_helpers():
    assert CYLINDER.aabb_centre == (2.5, 2.5, 5.0)
    assert CYLINDER.aabb_half_size == (0.5, 0.5, 5.0)
    moved = SPHERE.at(5.0)
    assert moved.centre == pytest.approx((1.0, 5.0, 4.0)) and moved.t == 5.0
    assert CYLINDER.at(2.0).centre == CYLINDER.centre
    assert TARGET.predict(13.35) == pytest.approx((4.0, 0.1, 8.0))


def _target_dict(**changes):
    d = json.loads(encode(TARGET))
    d.update(changes)
    return d


def _bad(d) -> bytes:
    return json.dumps(d).encode()


BAD_PAYLOADS = {
    "empty": b"",
    "garbage": b"\x00\xff\xfe not json",
    "not utf8": b'{"a": "\xff"}',
    "json array": b"[1, 2, 3]",
    "json string": b'"hello"',
    "truncated": encode(TARGET)[:-5],
    "NaN literal": encode(TARGET).replace(b"4.0", b"NaN"),
    "Infinity literal": encode(TARGET).replace(b"8.0", b"Infinity"),
    "huge number": encode(TARGET).replace(b"8.0", b"1e400"),
    "no schema": _bad({k: v for k, v in _target_dict().items() if k != "schema"}),
    "foreign schema": _bad(_target_dict(schema="someone-else/target")),
    "other version": _bad(_target_dict(v=2)),
    "version as string": _bad(_target_dict(v="1")),
    "version true": _bad(_target_dict(v=True)),
    "missing position": _bad({k: v for k, v in _target_dict().items() if k != "position"}),
    "position too short": _bad(_target_dict(position=[1.0, 2.0])),
    "position too long": _bad(_target_dict(position=[1, 2, 3, 4])),
    "position a string": _bad(_target_dict(position="1,2,3")),
    "position a dict": _bad(_target_dict(position={"x": 1, "y": 2, "z": 3})),
    "component a string": _bad(_target_dict(position=[1.0, "2", 3.0])),
    "component a bool": _bad(_target_dict(velocity=[True, 0, 0])),
    "component null": _bad(_target_dict(velocity=[None, 0, 0])),
    "t a string": _bad(_target_dict(t="now")),
    "negative t": _bad(_target_dict(t=-1.0)),
    "id a number": _bad(_target_dict(id=0)),
    "id with slash": _bad(_target_dict(id="a/b")),
    "id with star": _bad(_target_dict(id="*")),
    "id empty": _bad(_target_dict(id="")),
    "too large": b'{"schema": "uav-hunt/target", "pad": "' + b"x" * 70000 + b'"}',
}


@pytest.mark.parametrize("data", BAD_PAYLOADS.values(), ids=BAD_PAYLOADS.keys())
def test_bad_target_payloads_raise_payload_error(data):
    with pytest.raises(PayloadError):
        decode(data, TargetSample)
    with pytest.raises(PayloadError):
        decode(data)


def _obstacle_dict(obstacle, **changes):
    d = json.loads(encode(obstacle))
    d.update(changes)
    return d


BAD_OBSTACLES = {
    "unknown kind": _obstacle_dict(SPHERE, kind="cone"),
    "negative radius": _obstacle_dict(SPHERE, radius=-1.0),
    "zero radius": _obstacle_dict(CYLINDER, radius=0.0),
    "zero height": _obstacle_dict(CYLINDER, height=0),
    "missing height": {k: v for k, v in _obstacle_dict(CYLINDER).items() if k != "height"},
    "missing velocity": {k: v for k, v in _obstacle_dict(SPHERE).items() if k != "velocity"},
    "negative half extent": _obstacle_dict(BOX, half_extents=[1.0, -0.5, 1.0]),
    "half extents short": _obstacle_dict(BOX, half_extents=[1.0, 1.0]),
    "box without half extents": {
        k: v for k, v in _obstacle_dict(BOX).items() if k != "half_extents"
    },
    "radius a string": _obstacle_dict(SPHERE, radius="1"),
    "velocity NaN-ish": _obstacle_dict(SPHERE, velocity=[1e400, 0, 0]),
}


@pytest.mark.parametrize("d", BAD_OBSTACLES.values(), ids=BAD_OBSTACLES.keys())
def test_bad_obstacles_raise_payload_error(d):
    with pytest.raises(PayloadError):
        decode(json.dumps(d).encode(), Obstacle)


def _truth_dict(**changes):
    d = json.loads(encode(TRUTH))
    d.update(changes)
    return d


BAD_TRUTHS = {
    "sysid zero": _truth_dict(sysid=0),
    "sysid 256": _truth_dict(sysid=256),
    "sysid float": _truth_dict(sysid=3.0),
    "sysid string": _truth_dict(sysid="3"),
    "armed int": _truth_dict(armed=1),
    "collisions negative": _truth_dict(collisions=-1),
    "collisions float": _truth_dict(collisions=1.5),
    "negative exposure": _truth_dict(downwash_exposure_s=-0.1),
    "negative force": _truth_dict(downwash_force_n=-1.0),
    "zero mass": _truth_dict(mass_kg=0),
    "attitude not unit": _truth_dict(attitude=[2.0, 0, 0, 0]),
    "attitude three": _truth_dict(attitude=[1.0, 0, 0]),
    "last_hit number": _truth_dict(last_hit=3),
    "missing crashed": {k: v for k, v in _truth_dict().items() if k != "crashed"},
}


@pytest.mark.parametrize("d", BAD_TRUTHS.values(), ids=BAD_TRUTHS.keys())
def test_bad_truths_raise_payload_error(d):
    with pytest.raises(PayloadError):
        decode(json.dumps(d).encode(), VehicleTruth)


def test_optional_truth_fields_may_be_absent_and_unknown_keys_are_ignored():
    d = _truth_dict(future_field={"x": 1})
    del d["attitude"], d["last_hit"]
    truth = decode(json.dumps(d).encode(), VehicleTruth)
    assert truth.attitude is None and truth.last_hit is None and truth.sysid == 3


def test_expected_type_mismatch_is_rejected():
    with pytest.raises(PayloadError, match="expected schema"):
        decode(encode(TARGET), Obstacle)


def test_construction_validates_too():
    with pytest.raises(ValueError):
        TargetSample(math.nan, "0", (0, 0, 0))
    with pytest.raises(ValueError):
        Obstacle.sphere("s", (0, 0, 0), radius=-1)
    with pytest.raises(ValueError):
        Obstacle("x", "cone", (0, 0, 0))  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        VehicleTruth(0.0, 1, (0, 0, math.inf))


def test_key_layout():
    assert keys.target_key("lab", "0") == "hunt/lab/target/0"
    assert keys.obstacle_key("lab", "pillar") == "hunt/lab/obstacles/pillar"
    assert keys.truth_key("lab", 3) == "hunt/lab/truth/vehicle/3"
    assert keys.alive_key("lab", "world", 0) == "hunt/lab/alive/world/0"
    assert keys.target_selector("lab") == "hunt/lab/target/*"
    assert keys.obstacles_selector("lab") == "hunt/lab/obstacles/*"
    assert keys.truth_selector("lab") == "hunt/lab/truth/vehicle/*"
    assert keys.alive_selector("lab", "vehicle") == "hunt/lab/alive/vehicle/*"
    assert keys.parse_key("hunt/lab/truth/vehicle/3") == keys.ParsedKey("lab", "truth/vehicle", "3")
    assert keys.parse_key("hunt/lab/alive/world/0") == keys.ParsedKey("lab", "alive", "0", "world")
    assert keys.parse_key("hunt/lab/target/0") == keys.ParsedKey("lab", "target", "0")
    for foreign in ("other/lab/target/0", "hunt/lab/target", "hunt/lab/bogus/0", "hunt//target/0"):
        assert keys.parse_key(foreign) is None


@pytest.mark.parametrize("arena", ["", "a/b", "a*", "$x", "a#", "a?b", " a", 3])
def test_bad_arena_names(arena):
    with pytest.raises(keys.InvalidName):
        keys.validate_arena(arena)  # type: ignore[arg-type]
    with pytest.raises(keys.InvalidName):
        keys.target_key(arena, "0")  # type: ignore[arg-type]


def test_bad_ids():
    for bad in ("", "a/b", "**", -1, True):
        with pytest.raises(keys.InvalidName):
            keys.obstacle_key("lab", bad)  # type: ignore[arg-type]
    for bad in (0, 256, "3", True):
        with pytest.raises(keys.InvalidName):
            keys.truth_key("lab", bad)  # type: ignore[arg-type]
