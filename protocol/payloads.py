"""Payloads carried on the zenoh keys of protocol.keys, and their JSON encoding.

Every payload is one JSON object tagged with a schema name and a version::

    {"schema": "uav-hunt/target", "v": 1, "t": 12.35, "id": "0",
     "position": [4.0, 0.0, 8.0], "velocity": [0.0, 0.1, 0.0]}

Units are SI, vectors are in the ENU world frame, ``t`` is the publisher's simulation time in
seconds. ``decode`` raises PayloadError for anything that is not exactly a payload this build
understands: not UTF-8 JSON, not an object, a foreign schema or another version, a missing key,
a wrong type, a non-finite number, a vector of the wrong length, a non-positive size. Keys this
build does not know are ignored, so optional fields can be added without a version bump.

Pure: standard library (and protocol.keys) only.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal, TypeVar

from protocol.keys import InvalidName, validate_chunk

VERSION = 1
MAX_PAYLOAD_BYTES = 64 * 1024

SCHEMA_TARGET = "uav-hunt/target"
SCHEMA_OBSTACLE = "uav-hunt/obstacle"
SCHEMA_VEHICLE_TRUTH = "uav-hunt/vehicle-truth"
SCHEMA_NEIGHBOURS = "uav-hunt/neighbours"

Vec3 = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]
ObstacleKind = Literal["cylinder", "sphere", "box"]
OBSTACLE_KINDS: tuple[str, ...] = ("cylinder", "sphere", "box")


class PayloadError(ValueError):
    """A payload (or a value meant to become one) that is not valid."""


# ---------------------------------------------------------------------------------------------
# value checks shared by construction (__post_init__) and decoding


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _finite(value: Any, name: str) -> float:
    if not _is_number(value):
        raise PayloadError(f"{name}: expected a number, got {type(value).__name__}")
    out = float(value)
    if not math.isfinite(out):
        raise PayloadError(f"{name}: must be finite, got {out}")
    return out


def _positive(value: Any, name: str) -> float:
    out = _finite(value, name)
    if out <= 0.0:
        raise PayloadError(f"{name}: must be > 0, got {out}")
    return out


def _non_negative(value: Any, name: str) -> float:
    out = _finite(value, name)
    if out < 0.0:
        raise PayloadError(f"{name}: must be >= 0, got {out}")
    return out


def _vector(value: Any, n: int, name: str) -> tuple[float, ...]:
    if isinstance(value, str | bytes | Mapping):
        raise PayloadError(f"{name}: expected a list of {n} numbers, got {type(value).__name__}")
    try:
        items = list(value)  # lists, tuples and numpy arrays
    except TypeError:
        raise PayloadError(
            f"{name}: expected a list of {n} numbers, got {type(value).__name__}"
        ) from None
    if len(items) != n:
        raise PayloadError(f"{name}: expected {n} numbers, got {len(items)}")
    out = []
    for i, item in enumerate(items):
        if hasattr(item, "item") and not isinstance(item, int | float):  # numpy scalar
            item = item.item()
        out.append(_finite(item, f"{name}[{i}]"))
    return tuple(out)


def _vec3(value: Any, name: str) -> Vec3:
    x, y, z = _vector(value, 3, name)
    return (x, y, z)


def _ident(value: Any, name: str) -> str:
    if not isinstance(value, str):
        raise PayloadError(f"{name}: expected a string, got {type(value).__name__}")
    try:
        return validate_chunk(value, name)
    except InvalidName as exc:
        raise PayloadError(str(exc)) from None


def _integer(value: Any, name: str, lo: int, hi: int | None = None) -> int:
    if hasattr(value, "item") and not isinstance(value, int | float | bool):  # numpy scalar
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, int):
        raise PayloadError(f"{name}: expected an integer, got {type(value).__name__}")
    if value < lo or (hi is not None and value > hi):
        bound = f"{lo}..{hi}" if hi is not None else f">= {lo}"
        raise PayloadError(f"{name}: must be {bound}, got {value}")
    return value


def _boolean(value: Any, name: str) -> bool:
    if hasattr(value, "item") and not isinstance(value, int | float | bool):  # numpy bool
        value = value.item()
    if not isinstance(value, bool):
        raise PayloadError(f"{name}: expected true or false, got {type(value).__name__}")
    return value


def _set(obj: object, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


# ---------------------------------------------------------------------------------------------
# payloads


@dataclass(frozen=True)
class TargetSample:
    """Where a target is: position and velocity (ENU, m and m/s) at simulation time ``t``."""

    t: float
    id: str
    position: Vec3
    velocity: Vec3 = (0.0, 0.0, 0.0)

    SCHEMA = SCHEMA_TARGET

    def __post_init__(self) -> None:
        _set(self, "t", _non_negative(self.t, "t"))
        _set(self, "id", _ident(self.id, "id"))
        _set(self, "position", _vec3(self.position, "position"))
        _set(self, "velocity", _vec3(self.velocity, "velocity"))

    def predict(self, t: float) -> Vec3:
        """Position extrapolated at constant velocity to simulation time ``t``."""
        dt = t - self.t
        (px, py, pz), (vx, vy, vz) = self.position, self.velocity
        return (px + vx * dt, py + vy * dt, pz + vz * dt)

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": self.SCHEMA,
            "v": VERSION,
            "t": self.t,
            "id": self.id,
            "position": list(self.position),
            "velocity": list(self.velocity),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TargetSample:
        _check_header(d, cls.SCHEMA)
        return cls(
            t=_get(d, "t"),
            id=_get(d, "id"),
            position=_get(d, "position"),
            velocity=_get(d, "velocity"),
        )


@dataclass(frozen=True)
class Obstacle:
    """An obstacle: a vertical cylinder, a sphere or an axis-aligned box.

    ``centre`` is the reference point: for a ``sphere`` and a ``box`` their centre; for a
    ``cylinder`` the centre of its base disc (x, y, base z), so the cylinder spans
    ``centre[2] .. centre[2] + height``. Sizes: ``radius`` (cylinder, sphere), ``height``
    (cylinder), ``half_extents`` (box); fields a kind does not use are 0. ``velocity`` is
    non-zero for a moving obstacle; ``t`` is the simulation time ``centre`` refers to.
    Build them with ``Obstacle.cylinder``, ``Obstacle.sphere`` and ``Obstacle.box``.
    """

    id: str
    kind: ObstacleKind
    centre: Vec3
    radius: float = 0.0
    height: float = 0.0
    half_extents: Vec3 = (0.0, 0.0, 0.0)
    velocity: Vec3 = (0.0, 0.0, 0.0)
    t: float = 0.0

    SCHEMA = SCHEMA_OBSTACLE

    def __post_init__(self) -> None:
        _set(self, "id", _ident(self.id, "id"))
        if self.kind not in OBSTACLE_KINDS:
            raise PayloadError(
                f"kind: must be one of {', '.join(OBSTACLE_KINDS)}, got {self.kind!r}"
            )
        _set(self, "centre", _vec3(self.centre, "centre"))
        _set(self, "velocity", _vec3(self.velocity, "velocity"))
        _set(self, "t", _non_negative(self.t, "t"))
        if self.kind == "cylinder":
            _set(self, "radius", _positive(self.radius, "radius"))
            _set(self, "height", _positive(self.height, "height"))
            _set(self, "half_extents", (0.0, 0.0, 0.0))
        elif self.kind == "sphere":
            _set(self, "radius", _positive(self.radius, "radius"))
            _set(self, "height", 0.0)
            _set(self, "half_extents", (0.0, 0.0, 0.0))
        else:
            he = _vec3(self.half_extents, "half_extents")
            for i, h in enumerate(he):
                _positive(h, f"half_extents[{i}]")
            _set(self, "half_extents", he)
            _set(self, "radius", 0.0)
            _set(self, "height", 0.0)

    @classmethod
    def cylinder(
        cls,
        id: str,
        x: float,
        y: float,
        radius: float,
        height: float,
        base_z: float = 0.0,
        velocity: Sequence[float] = (0.0, 0.0, 0.0),
        t: float = 0.0,
    ) -> Obstacle:
        return cls(
            id,
            "cylinder",
            (x, y, base_z),
            radius=radius,
            height=height,
            # any 3 numbers: __post_init__ checks them and stores them as a Vec3
            velocity=velocity,  # type: ignore[arg-type]
            t=t,
        )

    @classmethod
    def sphere(
        cls,
        id: str,
        centre: Sequence[float],
        radius: float,
        velocity: Sequence[float] = (0.0, 0.0, 0.0),
        t: float = 0.0,
    ) -> Obstacle:
        # any 3 numbers: __post_init__ checks them and stores them as Vec3s
        return cls(id, "sphere", centre, radius=radius, velocity=velocity, t=t)  # type: ignore[arg-type]

    @classmethod
    def box(
        cls,
        id: str,
        centre: Sequence[float],
        half_extents: Sequence[float],
        velocity: Sequence[float] = (0.0, 0.0, 0.0),
        t: float = 0.0,
    ) -> Obstacle:
        # any 3 numbers: __post_init__ checks them and stores them as Vec3s
        return cls(id, "box", centre, half_extents=half_extents, velocity=velocity, t=t)  # type: ignore[arg-type]

    @property
    def is_moving(self) -> bool:
        return any(v != 0.0 for v in self.velocity)

    @property
    def aabb_centre(self) -> Vec3:
        """Centre of the axis-aligned bounding box."""
        if self.kind == "cylinder":
            x, y, z = self.centre
            return (x, y, z + self.height / 2.0)
        return self.centre

    @property
    def aabb_half_size(self) -> Vec3:
        """Half sizes of the axis-aligned bounding box."""
        if self.kind == "cylinder":
            return (self.radius, self.radius, self.height / 2.0)
        if self.kind == "sphere":
            return (self.radius, self.radius, self.radius)
        return self.half_extents

    def at(self, t: float) -> Obstacle:
        """This obstacle moved at constant velocity to simulation time ``t``."""
        if t == self.t:
            return self
        if not self.is_moving:
            return replace(self, t=max(t, 0.0))
        dt = t - self.t
        (cx, cy, cz), (vx, vy, vz) = self.centre, self.velocity
        return replace(self, centre=(cx + vx * dt, cy + vy * dt, cz + vz * dt), t=max(t, 0.0))

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "schema": self.SCHEMA,
            "v": VERSION,
            "t": self.t,
            "id": self.id,
            "kind": self.kind,
            "centre": list(self.centre),
        }
        if self.kind == "cylinder":
            d["radius"] = self.radius
            d["height"] = self.height
        elif self.kind == "sphere":
            d["radius"] = self.radius
        else:
            d["half_extents"] = list(self.half_extents)
        d["velocity"] = list(self.velocity)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Obstacle:
        _check_header(d, cls.SCHEMA)
        kind = _get(d, "kind")
        if not isinstance(kind, str) or kind not in OBSTACLE_KINDS:
            raise PayloadError(f"kind: must be one of {', '.join(OBSTACLE_KINDS)}, got {kind!r}")
        common = dict(
            id=_get(d, "id"), centre=_get(d, "centre"), velocity=_get(d, "velocity"), t=_get(d, "t")
        )
        if kind == "cylinder":
            return cls(
                kind="cylinder", radius=_get(d, "radius"), height=_get(d, "height"), **common
            )
        if kind == "sphere":
            return cls(kind="sphere", radius=_get(d, "radius"), **common)
        return cls(kind="box", half_extents=_get(d, "half_extents"), **common)


@dataclass(frozen=True)
class VehicleTruth:
    """One vehicle's simulation truth (never read by the GCS).

    position and velocity ENU world frame (m, m/s); attitude an optional unit quaternion
    (w, x, y, z) rotating body FLU vectors into ENU (the ROS convention); thrust_n the total rotor
    thrust (N, drives the downwash the vehicle causes on others); mass_kg; radius_m the sphere
    used for collisions; downwash_force_n the downwash force this vehicle feels now (N, >= 0);
    downwash_exposure_s the accumulated seconds with a downwash force above the threshold;
    collided true while in contact with an obstacle or vehicle; collisions the number of
    contacts so far; crashed true once the motors stopped after a collision; last_hit names the
    last thing hit ("obstacle:<id>" or "vehicle:<sysid>").
    """

    t: float
    sysid: int
    position: Vec3
    velocity: Vec3 = (0.0, 0.0, 0.0)
    attitude: Quaternion | None = None
    thrust_n: float = 0.0
    mass_kg: float = 1.0
    radius_m: float = 0.25
    armed: bool = False
    downwash_force_n: float = 0.0
    downwash_exposure_s: float = 0.0
    collided: bool = False
    collisions: int = 0
    crashed: bool = False
    last_hit: str | None = None

    SCHEMA = SCHEMA_VEHICLE_TRUTH

    def __post_init__(self) -> None:
        _set(self, "t", _non_negative(self.t, "t"))
        _set(self, "sysid", _integer(self.sysid, "sysid", 1, 255))
        _set(self, "position", _vec3(self.position, "position"))
        _set(self, "velocity", _vec3(self.velocity, "velocity"))
        if self.attitude is not None:
            q = _vector(self.attitude, 4, "attitude")
            norm = math.sqrt(sum(c * c for c in q))
            if not 0.9 < norm < 1.1:
                raise PayloadError(f"attitude: must be a unit quaternion, norm {norm:.3f}")
            _set(self, "attitude", q)
        _set(self, "thrust_n", _non_negative(self.thrust_n, "thrust_n"))
        _set(self, "mass_kg", _positive(self.mass_kg, "mass_kg"))
        _set(self, "radius_m", _positive(self.radius_m, "radius_m"))
        _set(self, "armed", _boolean(self.armed, "armed"))
        _set(self, "downwash_force_n", _non_negative(self.downwash_force_n, "downwash_force_n"))
        _set(
            self,
            "downwash_exposure_s",
            _non_negative(self.downwash_exposure_s, "downwash_exposure_s"),
        )
        _set(self, "collided", _boolean(self.collided, "collided"))
        _set(self, "collisions", _integer(self.collisions, "collisions", 0))
        _set(self, "crashed", _boolean(self.crashed, "crashed"))
        if self.last_hit is not None and not isinstance(self.last_hit, str):
            raise PayloadError(
                f"last_hit: expected a string or null, got {type(self.last_hit).__name__}"
            )

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": self.SCHEMA,
            "v": VERSION,
            "t": self.t,
            "sysid": self.sysid,
            "position": list(self.position),
            "velocity": list(self.velocity),
            "attitude": None if self.attitude is None else list(self.attitude),
            "thrust_n": self.thrust_n,
            "mass_kg": self.mass_kg,
            "radius_m": self.radius_m,
            "armed": self.armed,
            "downwash_force_n": self.downwash_force_n,
            "downwash_exposure_s": self.downwash_exposure_s,
            "collided": self.collided,
            "collisions": self.collisions,
            "crashed": self.crashed,
            "last_hit": self.last_hit,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> VehicleTruth:
        _check_header(d, cls.SCHEMA)
        required = (
            "t",
            "sysid",
            "position",
            "velocity",
            "thrust_n",
            "mass_kg",
            "radius_m",
            "armed",
            "downwash_force_n",
            "downwash_exposure_s",
            "collided",
            "collisions",
            "crashed",
        )
        kwargs = {name: _get(d, name) for name in required}
        return cls(attitude=d.get("attitude"), last_hit=d.get("last_hit"), **kwargs)


Payload = TargetSample | Obstacle | VehicleTruth
P = TypeVar("P", TargetSample, Obstacle, VehicleTruth)

_BY_SCHEMA: dict[str, type[TargetSample] | type[Obstacle] | type[VehicleTruth]] = {
    SCHEMA_TARGET: TargetSample,
    SCHEMA_OBSTACLE: Obstacle,
    SCHEMA_VEHICLE_TRUTH: VehicleTruth,
}


def _get(d: Mapping[str, Any], name: str) -> Any:
    try:
        return d[name]
    except KeyError:
        raise PayloadError(f"missing key {name!r}") from None


def _check_header(d: Mapping[str, Any], schema: str) -> None:
    if not isinstance(d, Mapping):
        raise PayloadError(f"expected a JSON object, got {type(d).__name__}")
    got = d.get("schema")
    if got != schema:
        raise PayloadError(f"expected schema {schema!r}, got {got!r}")
    version = d.get("v")
    if version != VERSION or isinstance(version, bool):
        raise PayloadError(
            f"unsupported version {version!r} of {schema} (this build reads {VERSION})"
        )


def _reject_constant(name: str) -> Any:
    raise PayloadError(f"non-finite number {name} in JSON")


def encode(value: Payload) -> bytes:
    """The JSON bytes of a payload (compact, UTF-8, never NaN)."""
    try:
        return json.dumps(value.to_dict(), separators=(",", ":"), allow_nan=False).encode()
    except (AttributeError, ValueError, TypeError) as exc:
        raise PayloadError(f"cannot encode {type(value).__name__}: {exc}") from exc


def json_object(data: bytes | bytearray | memoryview | str, max_bytes: int) -> dict[str, Any]:
    """The JSON object a payload holds (at most ``max_bytes``, UTF-8, no NaN or infinity);
    PayloadError for anything else. The first step of every payload decoder."""
    if isinstance(data, memoryview | bytearray):
        data = bytes(data)
    if isinstance(data, bytes):
        if len(data) > max_bytes:
            raise PayloadError(f"payload of {len(data)} bytes exceeds {max_bytes}")
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise PayloadError(f"not UTF-8: {exc}") from None
    elif isinstance(data, str):
        text = data
    else:
        raise PayloadError(f"expected bytes or str, got {type(data).__name__}")
    try:
        obj = json.loads(text, parse_constant=_reject_constant)
    except PayloadError:
        raise
    except (ValueError, RecursionError) as exc:
        raise PayloadError(f"not JSON: {exc}") from None
    if not isinstance(obj, dict):
        raise PayloadError(f"expected a JSON object, got {type(obj).__name__}")
    return obj


def encode_neighbours(t: float, sysid: int, truths: Sequence[bytes]) -> bytes:
    """The world's relay to vehicle ``sysid`` (``keys.near_key``): the truths of the vehicles
    near it at simulation time ``t``, each spliced in as the bytes its vehicle published
    (already validated by the relay: no re-encoding)::

        {"schema": "uav-hunt/neighbours", "v": 1, "t": 3.2, "sysid": 4,
         "neighbours": [<VehicleTruth>, ...]}
    """
    head = json.dumps(
        {
            "schema": SCHEMA_NEIGHBOURS,
            "v": VERSION,
            "t": _non_negative(t, "t"),
            "sysid": _integer(sysid, "sysid", 1, 255),
        },
        separators=(",", ":"),
        allow_nan=False,
    )
    return head[:-1].encode() + b',"neighbours":[' + b",".join(truths) + b"]}"


def decode_neighbours(
    data: bytes | bytearray | memoryview | str, sysid: int
) -> tuple[float, tuple[VehicleTruth, ...]]:
    """(t, neighbours) of a relay meant for vehicle ``sysid``; PayloadError for anything else
    (another vehicle's relay, a neighbour that is the vehicle itself or listed twice)."""
    obj = json_object(data, MAX_PAYLOAD_BYTES)
    _check_header(obj, SCHEMA_NEIGHBOURS)
    t = _non_negative(_get(obj, "t"), "t")
    if _integer(_get(obj, "sysid"), "sysid", 1, 255) != sysid:
        raise PayloadError(f"neighbours of sysid {obj['sysid']}, expected {sysid}")
    items = _get(obj, "neighbours")
    if not isinstance(items, list):
        raise PayloadError(f"neighbours: expected a list, got {type(items).__name__}")
    out: list[VehicleTruth] = []
    seen = {sysid}
    for i, item in enumerate(items):
        try:
            truth = VehicleTruth.from_dict(item)
        except PayloadError as exc:
            raise PayloadError(f"neighbours[{i}]: {exc}") from None
        except (TypeError, ValueError, OverflowError) as exc:
            raise PayloadError(f"neighbours[{i}]: {exc}") from None
        if truth.sysid in seen:
            raise PayloadError(f"neighbours[{i}]: sysid {truth.sysid} is this vehicle or repeated")
        seen.add(truth.sysid)
        out.append(truth)
    return t, tuple(out)


def decode(data: bytes | bytearray | memoryview | str, expected: type[P] | None = None) -> P:
    """Decode one payload; when ``expected`` is given, only that payload type is accepted.

    Raises PayloadError for anything wrong; never another exception.
    """
    obj = json_object(data, MAX_PAYLOAD_BYTES)
    schema = obj.get("schema")
    if expected is not None:
        cls: Any = expected
        if schema != expected.SCHEMA:
            raise PayloadError(f"expected schema {expected.SCHEMA!r}, got {schema!r}")
    else:
        cls = _BY_SCHEMA.get(schema) if isinstance(schema, str) else None
        if cls is None:
            raise PayloadError(f"unknown schema {schema!r}")
    try:
        return cls.from_dict(obj)
    except PayloadError:
        raise
    except (TypeError, ValueError, OverflowError) as exc:  # belt and braces
        raise PayloadError(f"invalid {schema}: {exc}") from None
