"""What the ground station publishes beyond the picture (versioned JSON payloads, pure:
standard library and protocol only).

Operator commands to a simulated world: :class:`MoveTarget` goes on
``keys.world_control_key(arena, "move_target")``: the operator's ``target X,Y,Z`` in the
console; the world process moves a static target there (and ignores it, with a warning, for a
moving one)::

    {"schema": "uav-hunt/move-target", "v": 1, "position": [1.0, 2.0, 7.0]}

``decode_move_target`` raises :class:`protocol.payloads.PayloadError` for anything else.

The ground station's state, for watchers (``uav-hunt console --attach``), on
``keys.gcs_key(arena, what)`` (``hunt/<arena>/gcs/<what>``):

- ``status``: :class:`GcsStatus`: phase, strategy, control mode, clock, hunt time, capture
  progress, path so far, min separation, the picture's age and staleness, the target as the
  GCS sees it;
- ``vehicles``: :class:`FleetStatus`: a :class:`VehicleStatus` row per vehicle (link,
  heartbeat age, PX4 mode label, armed, landed state, ENU position and velocity, battery,
  assigned vertex and the distance to it, warnings);
- ``plan``: :class:`GcsPlan`: the arena's bounds, the obstacles as the GCS sees them, the
  formation vertices and each hunter's planned path (sampled points);
- ``events``: :class:`GcsEvents`: event-log lines (STATUSTEXTs, command outcomes, phase
  changes, faults), each with its simulation time and a sequence number.

Every payload is one JSON object tagged with its schema and version, SI units, ENU world
frame, ``t`` the GCS's simulation time. :func:`decode_gcs` raises PayloadError for anything
that is not exactly such a payload (foreign schema, other version, missing key, wrong type,
non-finite number, too large), never another exception; unknown keys are ignored.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

from protocol.payloads import (
    MAX_PAYLOAD_BYTES,
    Obstacle,
    PayloadError,
    Vec3,
    _boolean,
    _check_header,
    _finite,
    _get,
    _integer,
    _non_negative,
    _set,
    _vec3,
    json_object,
)

SCHEMA_MOVE_TARGET = "uav-hunt/move-target"
VERSION = 1


@dataclass(frozen=True)
class MoveTarget:
    """The operator's request to move the simulated static target (ENU, m)."""

    position: tuple[float, float, float]  # ENU, m

    def __post_init__(self) -> None:
        p = tuple(self.position)
        if len(p) != 3 or not all(
            isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c) for c in p
        ):
            raise PayloadError(f"position: must be three finite numbers, got {self.position!r}")
        object.__setattr__(self, "position", tuple(float(c) for c in p))


def encode_move_target(m: MoveTarget) -> bytes:
    return json.dumps(
        {"schema": SCHEMA_MOVE_TARGET, "v": VERSION, "position": list(m.position)},
        separators=(",", ":"),
    ).encode()


def decode_move_target(data: bytes) -> MoveTarget:
    """The MoveTarget a payload holds; PayloadError for anything else."""
    d = json_object(data, MAX_PAYLOAD_BYTES)
    if d.get("schema") != SCHEMA_MOVE_TARGET or d.get("v") != VERSION:
        raise PayloadError(f"expected schema {SCHEMA_MOVE_TARGET} v{VERSION}, got "
                           f"{d.get('schema')!r} v{d.get('v')!r}")
    if not isinstance(d.get("position"), list):
        raise PayloadError("position: missing or not a list")
    return MoveTarget(tuple(d["position"]))


# ---------------------------------------------------------------------------------------------
# the ground station's state, for watchers

SCHEMA_GCS_STATUS = "uav-hunt/gcs-status"
SCHEMA_GCS_VEHICLES = "uav-hunt/gcs-vehicles"
SCHEMA_GCS_PLAN = "uav-hunt/gcs-plan"
SCHEMA_GCS_EVENTS = "uav-hunt/gcs-events"

PHASES = ("idle", "takeoff", "approach", "hunt", "captured", "landing", "landed")
EVENT_LEVELS = ("info", "ok", "warning", "error", "phase")
MAX_TEXT = 400  # characters of one text field (an event line, a warning, a name)
MAX_VEHICLES = 255
MAX_PATH_POINTS = 256
DIGITS = 3  # mm / mm/s: what a watcher draws; keeps a 64-hunter plan under the size limit


def _text(value: Any, name: str, *, empty: bool = True) -> str:
    if not isinstance(value, str):
        raise PayloadError(f"{name}: expected a string, got {type(value).__name__}")
    if len(value) > MAX_TEXT:
        raise PayloadError(f"{name}: longer than {MAX_TEXT} characters")
    if not empty and not value:
        raise PayloadError(f"{name}: must not be empty")
    return value


def _one_of(value: Any, choices: Sequence[str], name: str) -> str:
    if not isinstance(value, str) or value not in choices:
        raise PayloadError(f"{name}: must be one of {', '.join(choices)}, got {value!r}")
    return value


def _opt(value: Any, check: Any, name: str) -> Any:
    return None if value is None else check(value, name)


def _fraction(value: Any, name: str) -> float:
    out = _finite(value, name)
    if not 0.0 <= out <= 1.0:
        raise PayloadError(f"{name}: must be within 0..1, got {out}")
    return out


def _items(value: Any, name: str, limit: int) -> list[Any]:
    if isinstance(value, str | bytes | Mapping) or not isinstance(value, Sequence):
        raise PayloadError(f"{name}: expected a list, got {type(value).__name__}")
    if len(value) > limit:
        raise PayloadError(f"{name}: more than {limit} items")
    return list(value)


def _sysid(value: Any, name: str = "sysid") -> int:
    return _integer(value, name, 1, 255)


def _r(x: float | None) -> float | None:
    return None if x is None else round(x, DIGITS)


def _rv(v: Sequence[float] | None) -> list[float] | None:
    return None if v is None else [round(c, DIGITS) for c in v]


@dataclass(frozen=True)
class GcsStatus:
    """The hunt panel: where the mission is (``hunt/<arena>/gcs/status``).

    ``t`` the GCS's clock (simulation s); ``elapsed_s`` since the hunt began;
    ``within`` of ``hunters`` inside ``capture_radius`` of their vertices, for ``hold_s``;
    ``captured_in_s`` the capture time once captured; ``path_m`` and ``min_separation_m``
    over the hunt so far; ``picture_age_s``/``picture_stale``/``picture_reason`` how fresh
    the target is; ``target`` where the GCS sees it (None: stale or never seen).
    """

    t: float
    phase: str
    strategy: str
    control: str
    scenario: str = ""
    arena: str = ""
    elapsed_s: float | None = None
    within: int = 0
    hunters: int = 0
    capture_radius: float = 0.0
    hold_s: float | None = None
    captured_in_s: float | None = None
    path_m: float = 0.0
    min_separation_m: float | None = None
    picture_age_s: float | None = None
    picture_stale: bool = False
    picture_reason: str = ""
    target: Vec3 | None = None

    SCHEMA = SCHEMA_GCS_STATUS

    def __post_init__(self) -> None:
        _set(self, "t", _non_negative(self.t, "t"))
        _set(self, "phase", _one_of(self.phase, PHASES, "phase"))
        for name in ("strategy", "control", "scenario", "arena", "picture_reason"):
            _set(self, name, _text(getattr(self, name), name))
        for name in ("elapsed_s", "hold_s", "captured_in_s", "min_separation_m",
                     "picture_age_s"):
            _set(self, name, _opt(getattr(self, name), _non_negative, name))
        _set(self, "within", _integer(self.within, "within", 0, MAX_VEHICLES))
        _set(self, "hunters", _integer(self.hunters, "hunters", 0, MAX_VEHICLES))
        _set(self, "capture_radius", _non_negative(self.capture_radius, "capture_radius"))
        _set(self, "path_m", _non_negative(self.path_m, "path_m"))
        _set(self, "picture_stale", _boolean(self.picture_stale, "picture_stale"))
        _set(self, "target", _opt(self.target, _vec3, "target"))

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": self.SCHEMA, "v": VERSION, "t": self.t, "phase": self.phase,
            "strategy": self.strategy, "control": self.control, "scenario": self.scenario,
            "arena": self.arena, "elapsed_s": self.elapsed_s, "within": self.within,
            "hunters": self.hunters, "capture_radius": self.capture_radius,
            "hold_s": self.hold_s, "captured_in_s": self.captured_in_s,
            "path_m": self.path_m, "min_separation_m": self.min_separation_m,
            "picture_age_s": self.picture_age_s, "picture_stale": self.picture_stale,
            "picture_reason": self.picture_reason, "target": _rv(self.target),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> GcsStatus:
        _check_header(d, cls.SCHEMA)
        required = ("t", "phase", "strategy", "control", "within", "hunters",
                    "capture_radius", "path_m", "picture_stale")
        optional = ("scenario", "arena", "elapsed_s", "hold_s", "captured_in_s",
                    "min_separation_m", "picture_age_s", "picture_reason", "target")
        kwargs = {name: _get(d, name) for name in required}
        kwargs.update({name: d[name] for name in optional if name in d})
        return cls(**kwargs)


@dataclass(frozen=True)
class VehicleStatus:
    """One fleet-table row as the GCS knows the vehicle.

    ``heartbeat_age_s`` None: never heard; ``mode`` PX4/QGroundControl's label (``Hold``,
    ``Offboard``, ...; ``-`` unknown); ``landed`` the MAV_LANDED_STATE name (``on_ground``,
    ``in_air``, ...); ``battery`` 0..1; ``vertex`` the formation vertex it is assigned (ENU)
    and ``vertex_distance`` how far it is; ``downwash_s`` simulation truth (None on real
    vehicles); ``warnings`` short texts (``link lost``, ``collision``, ...).
    """

    sysid: int
    linked: bool
    heartbeat_age_s: float | None
    mode: str
    armed: bool
    landed: str
    position: Vec3 | None = None
    velocity: Vec3 | None = None
    battery: float | None = None
    vertex: Vec3 | None = None
    vertex_distance: float | None = None
    downwash_s: float | None = None
    warnings: tuple[str, ...] = ()
    in_air: bool = False
    speed: float | None = None  # m/s (when the velocity is not sent)

    def __post_init__(self) -> None:
        _set(self, "sysid", _sysid(self.sysid))
        _set(self, "linked", _boolean(self.linked, "linked"))
        _set(self, "heartbeat_age_s", _opt(self.heartbeat_age_s, _non_negative,
                                           "heartbeat_age_s"))
        _set(self, "mode", _text(self.mode, "mode", empty=False))
        _set(self, "armed", _boolean(self.armed, "armed"))
        _set(self, "landed", _text(self.landed, "landed", empty=False))
        for name in ("position", "velocity", "vertex"):
            _set(self, name, _opt(getattr(self, name), _vec3, name))
        _set(self, "battery", _opt(self.battery, _fraction, "battery"))
        _set(self, "vertex_distance", _opt(self.vertex_distance, _non_negative,
                                           "vertex_distance"))
        _set(self, "downwash_s", _opt(self.downwash_s, _non_negative, "downwash_s"))
        warnings = _items(self.warnings, "warnings", 16)
        _set(self, "warnings", tuple(_text(w, f"warnings[{i}]") for i, w in enumerate(warnings)))
        _set(self, "in_air", _boolean(self.in_air, "in_air"))
        _set(self, "speed", _opt(self.speed, _non_negative, "speed"))

    def to_dict(self) -> dict[str, Any]:
        return {
            "sysid": self.sysid, "linked": self.linked, "heartbeat_age_s": self.heartbeat_age_s,
            "mode": self.mode, "armed": self.armed, "landed": self.landed,
            "position": _rv(self.position), "velocity": _rv(self.velocity),
            "battery": self.battery, "vertex": _rv(self.vertex),
            "vertex_distance": _r(self.vertex_distance), "downwash_s": self.downwash_s,
            "warnings": list(self.warnings), "in_air": self.in_air, "speed": _r(self.speed),
        }

    @classmethod
    def from_dict(cls, d: Any) -> VehicleStatus:
        if not isinstance(d, Mapping):
            raise PayloadError(f"vehicle: expected an object, got {type(d).__name__}")
        required = ("sysid", "linked", "heartbeat_age_s", "mode", "armed", "landed")
        optional = ("position", "velocity", "battery", "vertex", "vertex_distance",
                    "downwash_s", "warnings", "in_air", "speed")
        kwargs = {name: _get(d, name) for name in required}
        kwargs.update({name: d[name] for name in optional if name in d})
        return cls(**kwargs)


@dataclass(frozen=True)
class FleetStatus:
    """Every vehicle's row, by sysid (``hunt/<arena>/gcs/vehicles``)."""

    t: float
    vehicles: tuple[VehicleStatus, ...] = ()

    SCHEMA = SCHEMA_GCS_VEHICLES

    def __post_init__(self) -> None:
        _set(self, "t", _non_negative(self.t, "t"))
        rows = _items(self.vehicles, "vehicles", MAX_VEHICLES)
        for r in rows:
            if not isinstance(r, VehicleStatus):
                raise PayloadError(f"vehicles: expected VehicleStatus, got {type(r).__name__}")
        sysids = [r.sysid for r in rows]
        if len(set(sysids)) != len(sysids):
            raise PayloadError(f"vehicles: a sysid appears twice in {sysids}")
        _set(self, "vehicles", tuple(sorted(rows, key=lambda r: r.sysid)))

    @property
    def sysids(self) -> tuple[int, ...]:
        return tuple(r.sysid for r in self.vehicles)

    def to_dict(self) -> dict[str, Any]:
        return {"schema": self.SCHEMA, "v": VERSION, "t": self.t,
                "vehicles": [r.to_dict() for r in self.vehicles]}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FleetStatus:
        _check_header(d, cls.SCHEMA)
        rows = _items(_get(d, "vehicles"), "vehicles", MAX_VEHICLES)
        return cls(t=_get(d, "t"), vehicles=tuple(VehicleStatus.from_dict(r) for r in rows))


def _points(value: Any, name: str) -> tuple[Vec3, ...]:
    items = _items(value, name, MAX_PATH_POINTS)
    return tuple(_vec3(p, f"{name}[{i}]") for i, p in enumerate(items))


def _by_sysid(value: Any, name: str, check: Any) -> dict[int, Any]:
    if not isinstance(value, Mapping):
        raise PayloadError(f"{name}: expected a mapping sysid -> value, got "
                           f"{type(value).__name__}")
    if len(value) > MAX_VEHICLES:
        raise PayloadError(f"{name}: more than {MAX_VEHICLES} vehicles")
    return {_sysid(s, f"{name} sysid"): check(v, f"{name}[{s}]") for s, v in value.items()}


@dataclass(frozen=True)
class GcsPlan:
    """What the map shows beyond the vehicles (``hunt/<arena>/gcs/plan``): the arena
    (``lower``/``upper`` corners, ENU m), the obstacles as the GCS sees them, the formation
    vertices per sysid and each hunter's planned path (points, ENU m, in flight order)."""

    t: float
    lower: Vec3
    upper: Vec3
    obstacles: tuple[Obstacle, ...] = ()
    vertices: dict[int, Vec3] = field(default_factory=dict)
    paths: dict[int, tuple[Vec3, ...]] = field(default_factory=dict)

    SCHEMA = SCHEMA_GCS_PLAN

    def __post_init__(self) -> None:
        _set(self, "t", _non_negative(self.t, "t"))
        _set(self, "lower", _vec3(self.lower, "lower"))
        _set(self, "upper", _vec3(self.upper, "upper"))
        if any(lo >= hi for lo, hi in zip(self.lower, self.upper, strict=True)):
            raise PayloadError(f"lower {self.lower} must be below upper {self.upper}")
        obstacles = _items(self.obstacles, "obstacles", 1024)
        for o in obstacles:
            if not isinstance(o, Obstacle):
                raise PayloadError(f"obstacles: expected Obstacle, got {type(o).__name__}")
        _set(self, "obstacles", tuple(obstacles))
        _set(self, "vertices", _by_sysid(self.vertices, "vertices", _vec3))
        _set(self, "paths", _by_sysid(self.paths, "paths", _points))

    def to_dict(self) -> dict[str, Any]:
        obstacles = []
        for o in self.obstacles:
            od = o.to_dict()
            del od["schema"], od["v"]
            obstacles.append(od)
        return {
            "schema": self.SCHEMA, "v": VERSION, "t": self.t,
            "lower": list(self.lower), "upper": list(self.upper), "obstacles": obstacles,
            "vertices": [{"sysid": s, "p": _rv(v)} for s, v in sorted(self.vertices.items())],
            "paths": [{"sysid": s, "points": [_rv(p) for p in pts]}
                      for s, pts in sorted(self.paths.items())],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> GcsPlan:
        _check_header(d, cls.SCHEMA)
        obstacles = []
        for i, od in enumerate(_items(_get(d, "obstacles"), "obstacles", 1024)):
            if not isinstance(od, Mapping):
                raise PayloadError(f"obstacles[{i}]: expected an object")
            obstacles.append(Obstacle.from_dict(
                {**od, "schema": Obstacle.SCHEMA, "v": VERSION}))
        vertices = _pairs(_get(d, "vertices"), "vertices", "p")
        paths = _pairs(_get(d, "paths"), "paths", "points")
        return cls(t=_get(d, "t"), lower=_get(d, "lower"), upper=_get(d, "upper"),
                   obstacles=tuple(obstacles), vertices=vertices, paths=paths)


def _pairs(value: Any, name: str, what: str) -> dict[int, Any]:
    out: dict[int, Any] = {}
    for i, item in enumerate(_items(value, name, MAX_VEHICLES)):
        if not isinstance(item, Mapping):
            raise PayloadError(f"{name}[{i}]: expected an object")
        sysid = _sysid(_get(item, "sysid"), f"{name}[{i}].sysid")
        if sysid in out:
            raise PayloadError(f"{name}: sysid {sysid} appears twice")
        out[sysid] = _get(item, what)
    return out


@dataclass(frozen=True)
class GcsEvent:
    """One event-log line: ``seq`` counts the GCS's events from 0 (a watcher sees gaps and
    repeats), ``t`` its simulation time, ``level`` how to show it (``info``, ``ok``,
    ``warning``, ``error``, ``phase``)."""

    seq: int
    t: float
    text: str
    level: str = "info"

    def __post_init__(self) -> None:
        _set(self, "seq", _integer(self.seq, "seq", 0))
        _set(self, "t", _non_negative(self.t, "t"))
        _set(self, "text", _text(self.text, "text"))
        _set(self, "level", _one_of(self.level, EVENT_LEVELS, "level"))

    def to_dict(self) -> dict[str, Any]:
        return {"seq": self.seq, "t": self.t, "text": self.text, "level": self.level}

    @classmethod
    def from_dict(cls, d: Any) -> GcsEvent:
        if not isinstance(d, Mapping):
            raise PayloadError(f"event: expected an object, got {type(d).__name__}")
        return cls(seq=_get(d, "seq"), t=_get(d, "t"), text=_get(d, "text"),
                   level=d.get("level", "info"))


MAX_EVENTS = 200  # per payload


@dataclass(frozen=True)
class GcsEvents:
    """Event-log lines, oldest first (``hunt/<arena>/gcs/events``)."""

    events: tuple[GcsEvent, ...]

    SCHEMA = SCHEMA_GCS_EVENTS

    def __post_init__(self) -> None:
        items = _items(self.events, "events", MAX_EVENTS)
        for e in items:
            if not isinstance(e, GcsEvent):
                raise PayloadError(f"events: expected GcsEvent, got {type(e).__name__}")
        _set(self, "events", tuple(items))

    def to_dict(self) -> dict[str, Any]:
        return {"schema": self.SCHEMA, "v": VERSION,
                "events": [e.to_dict() for e in self.events]}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> GcsEvents:
        _check_header(d, cls.SCHEMA)
        items = _items(_get(d, "events"), "events", MAX_EVENTS)
        return cls(tuple(GcsEvent.from_dict(e) for e in items))


GcsPayload = GcsStatus | FleetStatus | GcsPlan | GcsEvents
G = TypeVar("G", GcsStatus, FleetStatus, GcsPlan, GcsEvents)

_BY_SCHEMA: dict[str, Any] = {
    c.SCHEMA: c for c in (GcsStatus, FleetStatus, GcsPlan, GcsEvents)
}


def encode_gcs(value: GcsPayload) -> bytes:
    """The compact JSON bytes of a GCS payload; PayloadError when it is larger than
    MAX_PAYLOAD_BYTES (a caller sends less: fewer path points) or not encodable."""
    try:
        data = json.dumps(value.to_dict(), separators=(",", ":"), allow_nan=False).encode()
    except (AttributeError, ValueError, TypeError) as exc:
        raise PayloadError(f"cannot encode {type(value).__name__}: {exc}") from None
    if len(data) > MAX_PAYLOAD_BYTES:
        raise PayloadError(f"{type(value).__name__} of {len(data)} bytes is larger than "
                           f"{MAX_PAYLOAD_BYTES}")
    return data


def decode_gcs(data: bytes | bytearray | memoryview | str, expected: type[G]) -> G:
    """Decode one GCS payload of type ``expected``; PayloadError for anything else."""
    obj = json_object(data, MAX_PAYLOAD_BYTES)
    if obj.get("schema") != expected.SCHEMA:
        raise PayloadError(f"expected schema {expected.SCHEMA!r}, got {obj.get('schema')!r}")
    try:
        return expected.from_dict(obj)
    except PayloadError:
        raise
    except (TypeError, ValueError, OverflowError, KeyError) as exc:  # belt and braces
        raise PayloadError(f"invalid {expected.SCHEMA}: {exc}") from None


__all__ = [
    "EVENT_LEVELS",
    "PHASES",
    "SCHEMA_GCS_EVENTS",
    "SCHEMA_GCS_PLAN",
    "SCHEMA_GCS_STATUS",
    "SCHEMA_GCS_VEHICLES",
    "SCHEMA_MOVE_TARGET",
    "FleetStatus",
    "GcsEvent",
    "GcsEvents",
    "GcsPlan",
    "GcsStatus",
    "MoveTarget",
    "VehicleStatus",
    "decode_gcs",
    "decode_move_target",
    "encode_gcs",
    "encode_move_target",
]
