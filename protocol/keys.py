"""The zenoh key layout every process agrees on.

::

    hunt/<arena>/target/<id>              TargetSample (the perception picture)
    hunt/<arena>/obstacles/<id>           Obstacle (the perception picture)
    hunt/<arena>/truth/vehicle/<sysid>    VehicleTruth (simulation only; the GCS never reads it)
    hunt/<arena>/truth/near/<sysid>       the truth of the vehicles that can act on <sysid>
                                          (downwash, contact), relayed by the world process
    hunt/<arena>/alive/<role>/<id>        liveliness tokens (role: world, vehicle, gcs, ...)
    hunt/<arena>/world/control/<what>     operator commands to a simulated world
                                          (protocol.gcs_state; e.g. move_target)
    hunt/<arena>/gcs/<what>               the ground station's state for watchers
                                          (protocol.gcs_state: status, vehicles, plan, events)
    hunt/<arena>/alive/gcs/<id>           a ground station is up (its liveliness token)

``<arena>`` separates simultaneous runs on one zenoh network. Every variable part is one key
chunk: non-empty, and free of ``/`` and of the characters zenoh reserves for globs and
selectors (``*``, ``$``, ``#``, ``?``).
"""

from __future__ import annotations

from dataclasses import dataclass

ROOT = "hunt"
_FORBIDDEN = frozenset("/*$#?")

ROLE_WORLD = "world"
ROLE_VEHICLE = "vehicle"
ROLE_GCS = "gcs"


class InvalidName(ValueError):
    """A name that cannot be a chunk of our key layout."""


def validate_chunk(value: str, what: str = "name") -> str:
    """Return ``value`` if it is usable as a single key chunk, else raise InvalidName."""
    if not isinstance(value, str):
        raise InvalidName(f"{what} must be a string, got {type(value).__name__}")
    if not value:
        raise InvalidName(f"{what} must not be empty")
    bad = sorted(set(value) & _FORBIDDEN)
    if bad:
        raise InvalidName(f"{what} {value!r} must not contain {' '.join(bad)}")
    if value != value.strip() or any(ord(c) < 0x20 for c in value):
        raise InvalidName(f"{what} {value!r} must not contain whitespace at its ends or controls")
    return value


def validate_arena(arena: str) -> str:
    """Return ``arena`` if it is a valid arena name, else raise InvalidName."""
    return validate_chunk(arena, "arena")


def _id(value: str | int, what: str) -> str:
    if isinstance(value, bool):
        raise InvalidName(f"{what} must be a string or int, got bool")
    if isinstance(value, int):
        if value < 0:
            raise InvalidName(f"{what} must not be negative, got {value}")
        return str(value)
    return validate_chunk(value, what)


def arena_prefix(arena: str) -> str:
    return f"{ROOT}/{validate_arena(arena)}"


def target_key(arena: str, target_id: str | int) -> str:
    return f"{arena_prefix(arena)}/target/{_id(target_id, 'target id')}"


def obstacle_key(arena: str, obstacle_id: str | int) -> str:
    return f"{arena_prefix(arena)}/obstacles/{_id(obstacle_id, 'obstacle id')}"


def truth_key(arena: str, sysid: int) -> str:
    if isinstance(sysid, bool) or not isinstance(sysid, int) or not 1 <= sysid <= 255:
        raise InvalidName(f"sysid must be an int in 1..255, got {sysid!r}")
    return f"{arena_prefix(arena)}/truth/vehicle/{sysid}"


def near_key(arena: str, sysid: int) -> str:
    """Where the world relays to vehicle ``sysid`` the truth of the vehicles near it."""
    return truth_key(arena, sysid).replace("/truth/vehicle/", "/truth/near/")


def alive_key(arena: str, role: str, ident: str | int) -> str:
    return f"{arena_prefix(arena)}/alive/{validate_chunk(role, 'role')}/{_id(ident, 'id')}"


WORLD_CONTROL_MOVE_TARGET = "move_target"


def world_control_key(arena: str, what: str) -> str:
    """Where an operator's command to the simulated world goes (the world subscribes)."""
    return f"{arena_prefix(arena)}/world/control/{validate_chunk(what, 'control')}"


GCS_STATUS = "status"
GCS_VEHICLES = "vehicles"
GCS_PLAN = "plan"
GCS_EVENTS = "events"
GCS_PARTS = (GCS_STATUS, GCS_VEHICLES, GCS_PLAN, GCS_EVENTS)


def gcs_key(arena: str, what: str) -> str:
    """Where the ground station publishes one part of its state (``GCS_PARTS``)."""
    if what not in GCS_PARTS:
        raise InvalidName(f"gcs part must be one of {', '.join(GCS_PARTS)}, got {what!r}")
    return f"{arena_prefix(arena)}/gcs/{what}"


def gcs_selector(arena: str) -> str:
    """Every part of the ground station's state of an arena."""
    return f"{arena_prefix(arena)}/gcs/*"


def gcs_alive_key(arena: str, ident: str | int) -> str:
    """A ground station's liveliness token."""
    return alive_key(arena, ROLE_GCS, ident)


def target_selector(arena: str) -> str:
    """All targets of an arena."""
    return f"{arena_prefix(arena)}/target/*"


def obstacles_selector(arena: str) -> str:
    """All obstacles of an arena (also the world's queryable)."""
    return f"{arena_prefix(arena)}/obstacles/*"


def truth_selector(arena: str) -> str:
    """All vehicles' simulation truth of an arena."""
    return f"{arena_prefix(arena)}/truth/vehicle/*"


def alive_selector(arena: str, role: str | None = None) -> str:
    """Liveliness tokens of one role, or of every role when ``role`` is None."""
    if role is None:
        return f"{arena_prefix(arena)}/alive/*/*"
    return f"{arena_prefix(arena)}/alive/{validate_chunk(role, 'role')}/*"


@dataclass(frozen=True)
class ParsedKey:
    """A concrete key of our layout, split into its parts."""

    arena: str
    kind: str  # "target", "obstacles", "truth/vehicle", "truth/near", "alive" or "gcs"
    ident: str
    role: str | None = None  # only for "alive"


def parse_key(key: str) -> ParsedKey | None:
    """Split a concrete key of our layout; None for anything else (foreign or malformed)."""
    parts = str(key).split("/")
    if len(parts) < 4 or parts[0] != ROOT:
        return None
    try:
        for chunk in parts[1:]:
            validate_chunk(chunk)
    except InvalidName:
        return None
    arena, rest = parts[1], parts[2:]
    if len(rest) == 2 and rest[0] in ("target", "obstacles"):
        return ParsedKey(arena, rest[0], rest[1])
    if len(rest) == 3 and rest[0] == "truth" and rest[1] in ("vehicle", "near"):
        return ParsedKey(arena, f"truth/{rest[1]}", rest[2])
    if len(rest) == 2 and rest[0] == "gcs" and rest[1] in GCS_PARTS:
        return ParsedKey(arena, "gcs", rest[1])
    if len(rest) == 3 and rest[0] == "alive":
        return ParsedKey(arena, "alive", rest[2], role=rest[1])
    return None
