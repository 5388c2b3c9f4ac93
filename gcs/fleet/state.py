"""What the fleet knows of one vehicle at one instant: frozen values, world ENU, SI units."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from protocol.mavlink import mavlink
from protocol.px4 import FlightMode

from .events import StatusText
from .frames import LocalFrame, Quaternion, Vec3

M = mavlink


class LandedState(IntEnum):
    """MAV_LANDED_STATE (EXTENDED_SYS_STATE.landed_state)."""

    UNDEFINED = M.MAV_LANDED_STATE_UNDEFINED
    ON_GROUND = M.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = M.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = M.MAV_LANDED_STATE_TAKEOFF
    LANDING = M.MAV_LANDED_STATE_LANDING


@dataclass(frozen=True)
class Attitude:
    """Body FRD attitude in NED (ATTITUDE), radians; yaw_enu is the world-frame heading."""

    roll: float
    pitch: float
    yaw: float  # NED: clockwise from north
    yaw_enu: float  # ENU: counter-clockwise from east
    rollspeed: float
    pitchspeed: float
    yawspeed: float
    q_ned: Quaternion | None = None  # w, x, y, z (ATTITUDE_QUATERNION), if streamed


@dataclass(frozen=True)
class Battery:
    """A vehicle's battery: voltage, current, remaining charge and the message it came from."""

    voltage_v: float | None
    current_a: float | None
    remaining: float | None  # 0..1
    source: str  # "SYS_STATUS" or "BATTERY_STATUS"


@dataclass(frozen=True)
class VehicleState:
    """What the fleet knows of one vehicle at one instant (world ENU, SI units)."""

    sysid: int
    connected: bool  # heartbeat seen and the link not lost
    link_lost: bool
    heartbeat_age_s: float | None  # simulation seconds since the last heartbeat
    message_age_s: float | None  # simulation seconds since the last frame of any kind
    mode: FlightMode | None  # decoded PX4 custom mode (None: unknown / not custom)
    custom_mode: int | None
    base_mode: int | None
    system_status: int | None
    armed: bool
    landed_state: LandedState
    battery: Battery | None
    position: Vec3 | None  # world ENU, m (None until the local frame is known)
    velocity: Vec3 | None  # world ENU, m/s
    attitude: Attitude | None
    home: Vec3 | None  # world ENU, m
    home_alt_amsl: float | None
    local_frame: LocalFrame | None
    position_ned: Vec3 | None  # as reported, the vehicle's own local NED
    velocity_ned: Vec3 | None
    vehicle_time_s: float | None  # the vehicle's time since boot (simulation s), latest seen
    status_texts: tuple[StatusText, ...]
    # the vehicle's time since boot at which position / velocity were measured (simulation s)
    position_time_s: float | None = None

    @property
    def in_air(self) -> bool:
        return self.landed_state in (LandedState.IN_AIR, LandedState.TAKEOFF, LandedState.LANDING)

    @property
    def ready(self) -> bool:
        """Connected, with a world position and a home: commands and setpoints can go."""
        return self.connected and self.position is not None and self.home is not None

    def summary(self) -> str:
        mode = self.mode.name if self.mode is not None else "?"
        pos = (
            "?"
            if self.position is None
            else "(" + ", ".join(f"{c:.2f}" for c in self.position) + ")"
        )
        link = "lost" if self.link_lost else ("up" if self.connected else "none")
        return (
            f"link {link}, {mode}, {'armed' if self.armed else 'disarmed'}, "
            f"{self.landed_state.name}, pos {pos}"
        )
