"""MAVLink enums the fleet speaks in, as Python enums over pymavlink's own values.

A leaf of :mod:`gcs.fleet`: the command client, the parameter client and the
errors all import it, and it imports none of them.
"""

from __future__ import annotations

from enum import IntEnum

from protocol.mavlink import mavlink

M = mavlink


class MavResult(IntEnum):
    """MAV_RESULT of a COMMAND_ACK."""

    ACCEPTED = M.MAV_RESULT_ACCEPTED
    TEMPORARILY_REJECTED = M.MAV_RESULT_TEMPORARILY_REJECTED
    DENIED = M.MAV_RESULT_DENIED
    UNSUPPORTED = M.MAV_RESULT_UNSUPPORTED
    FAILED = M.MAV_RESULT_FAILED
    IN_PROGRESS = M.MAV_RESULT_IN_PROGRESS
    CANCELLED = 6  # MAV_RESULT_CANCELLED, not in this pymavlink's common.xml
    COMMAND_LONG_ONLY = M.MAV_RESULT_COMMAND_LONG_ONLY
    COMMAND_INT_ONLY = M.MAV_RESULT_COMMAND_INT_ONLY


class ParamType(IntEnum):
    """MAV_PARAM_TYPE of a parameter (PX4 uses INT32 and REAL32)."""

    UINT8 = M.MAV_PARAM_TYPE_UINT8
    INT8 = M.MAV_PARAM_TYPE_INT8
    UINT16 = M.MAV_PARAM_TYPE_UINT16
    INT16 = M.MAV_PARAM_TYPE_INT16
    UINT32 = M.MAV_PARAM_TYPE_UINT32
    INT32 = M.MAV_PARAM_TYPE_INT32
    REAL32 = M.MAV_PARAM_TYPE_REAL32

    @property
    def is_integer(self) -> bool:
        return self != ParamType.REAL32


def command_name(command: int) -> str:
    """MAV_CMD_* name of a command id (or its number if pymavlink does not know it)."""
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"MAV_CMD {command}"


