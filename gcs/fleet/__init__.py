"""The ground station's fleet: N PX4(-like) vehicles over MAVLink/UDP on one asyncio loop.

Modules (one job each):

- :mod:`fleet`: the Fleet (lifecycle, vehicles by sysid, events, GCS heartbeat).
- :mod:`vehicle`: VehicleHandle (state, commands, parameters, setpoints, waits).
- :mod:`link`: one vehicle's UDP endpoint, parsing, sysid filter, tlog hook.
- :mod:`connection`: ``udpin://`` / ``udpout://`` strings and the PX4 SITL port layout.
- :mod:`telemetry`: MAVLink telemetry -> VehicleState.
- :mod:`frames`: local NED <-> world ENU, the only frame conversion in the GCS.
- :mod:`commands`: COMMAND_LONG/INT with acks and retries.
- :mod:`params`: PARAM_REQUEST_READ / PARAM_SET with PX4 byte-wise encoding.
- :mod:`setpoints`: setpoint values, messages and the one scheduler task.
- :mod:`liveness`: link lost / back timers.
- :mod:`clock`: simulation time at speed factor K.
- :mod:`events`, :mod:`state`, :mod:`errors`, :mod:`config`, :mod:`tlog`.
"""

from .config import FleetConfig
from .connection import ConnectionSpec, parse_connection, sitl_connection, sitl_connections
from .enums import MavResult, ParamType
from .errors import (
    CommandError,
    CommandTimeout,
    EndpointError,
    FleetError,
    NotReady,
    ParamError,
    WaitTimeout,
)
from .events import (
    ArmedChanged,
    Connected,
    EventSubscription,
    FleetEvent,
    LandedStateChanged,
    LinkBack,
    LinkLost,
    ModeChanged,
    StatusText,
)
from .fleet import Fleet
from .frames import LocalFrame, attitude_q_ned, q_ned_from_euler
from .params import ParamValue
from .state import Attitude, Battery, LandedState, VehicleState
from .vehicle import VehicleHandle

__all__ = [
    "ArmedChanged",
    "Attitude",
    "Battery",
    "CommandError",
    "CommandTimeout",
    "Connected",
    "ConnectionSpec",
    "EndpointError",
    "EventSubscription",
    "Fleet",
    "FleetConfig",
    "FleetError",
    "FleetEvent",
    "LandedState",
    "LandedStateChanged",
    "LinkBack",
    "LinkLost",
    "LocalFrame",
    "MavResult",
    "ModeChanged",
    "NotReady",
    "ParamError",
    "ParamType",
    "ParamValue",
    "StatusText",
    "VehicleHandle",
    "VehicleState",
    "WaitTimeout",
    "attitude_q_ned",
    "parse_connection",
    "q_ned_from_euler",
    "sitl_connection",
    "sitl_connections",
]
