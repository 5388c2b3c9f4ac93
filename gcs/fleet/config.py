"""The fleet's settings: one frozen value shared by the fleet and its vehicle handles."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from protocol.constants import (
    ATTITUDE_SETPOINT_RATE_HZ,
    POSITION_SETPOINT_RATE_HZ,
    check_speed_factor,
)
from protocol.geodesy import GeoOrigin
from protocol.mavlink import mavlink
from protocol.px4 import DEFAULT_ORIGIN

M = mavlink


@dataclass(frozen=True)
class FleetConfig:
    """The fleet's settings: origin, speed factor K, GCS ids, rates, timeouts, tlogs."""

    origin: GeoOrigin = field(default_factory=lambda: GeoOrigin(*DEFAULT_ORIGIN))
    speed_factor: float = 1.0  # K: simulation s per wall s (1 with real PX4)
    gcs_sysid: int = 255
    gcs_compid: int = M.MAV_COMP_ID_MISSIONPLANNER  # 190
    target_compid: int = M.MAV_COMP_ID_AUTOPILOT1
    tlog_dir: Path | None = None
    position_rate_hz: float = POSITION_SETPOINT_RATE_HZ  # simulation Hz
    attitude_rate_hz: float = ATTITUDE_SETPOINT_RATE_HZ  # simulation Hz
    heartbeat_rate_hz: float = 1.0  # simulation Hz
    link_timeout_s: float = 3.0  # simulation s without heartbeat -> lost
    command_timeout_s: float = 0.5  # wall s per try
    command_tries: int = 3
    statustext_history: int = 20
    # msg id -> simulation Hz (0 stops the stream), sent with SET_MESSAGE_INTERVAL on connect.
    message_rates: tuple[tuple[int, float], ...] = ()
    # MAVLink 2 signing key (32 bytes): sign every frame, accept only good signatures.
    signing_key: bytes | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not 1 <= self.gcs_sysid <= 255:
            raise ValueError(f"gcs_sysid must be 1..255, got {self.gcs_sysid}")
        try:
            check_speed_factor(self.speed_factor)
        except ValueError as exc:
            raise ValueError(f"speed_factor {exc}") from None
        for name in (
            "position_rate_hz",
            "attitude_rate_hz",
            "heartbeat_rate_hz",
            "link_timeout_s",
            "command_timeout_s",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v}")
        if self.signing_key is not None and (
            len(self.signing_key) != 32 or self.signing_key == bytes(32)
        ):
            raise ValueError("signing_key must be 32 bytes, not all zero")
        if self.command_tries < 1:
            raise ValueError(f"command_tries must be >= 1, got {self.command_tries}")
