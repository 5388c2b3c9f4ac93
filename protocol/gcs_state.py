"""What the ground station publishes beyond the picture: operator commands to a simulated
world (versioned JSON payloads, pure: standard library and protocol only).

:class:`MoveTarget` goes on ``keys.world_control_key(arena, "move_target")``: the operator's
``target X,Y,Z`` in the console; the world process moves a static target there (and ignores
it, with a warning, for a moving one)::

    {"schema": "uav-hunt/move-target", "v": 1, "position": [1.0, 2.0, 7.0]}

``decode_move_target`` raises :class:`protocol.payloads.PayloadError` for anything else.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from protocol.payloads import MAX_PAYLOAD_BYTES, PayloadError

SCHEMA_MOVE_TARGET = "uav-hunt/move-target"
VERSION = 1


@dataclass(frozen=True)
class MoveTarget:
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
    if len(data) > MAX_PAYLOAD_BYTES:
        raise PayloadError(f"payload of {len(data)} bytes is larger than {MAX_PAYLOAD_BYTES}")
    try:
        d = json.loads(bytes(data).decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise PayloadError(f"not UTF-8 JSON: {e}") from None
    if not isinstance(d, dict):
        raise PayloadError("not a JSON object")
    if d.get("schema") != SCHEMA_MOVE_TARGET or d.get("v") != VERSION:
        raise PayloadError(f"expected schema {SCHEMA_MOVE_TARGET} v{VERSION}, got "
                           f"{d.get('schema')!r} v{d.get('v')!r}")
    if not isinstance(d.get("position"), list):
        raise PayloadError("position: missing or not a list")
    return MoveTarget(tuple(d["position"]))  # type: ignore[arg-type]


__all__ = ["SCHEMA_MOVE_TARGET", "MoveTarget", "decode_move_target", "encode_move_target"]
