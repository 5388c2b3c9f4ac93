"""Turns one vehicle's MAVLink telemetry into its current state.

Mutable accumulator, fed message by message; ``snapshot()`` gives the frozen
VehicleState. Positions and velocities are converted to the world ENU frame
here, through :mod:`frames`, once the vehicle's local frame is known.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable

from protocol.geodesy import GeoOrigin
from protocol.mavlink import MAVLinkMessage, mavlink
from protocol.px4 import FlightMode, decode_custom_mode

from . import frames
from .events import ArmedChanged, FleetEvent, LandedStateChanged, ModeChanged, StatusText
from .frames import LocalFrame, Quaternion, Vec3
from .state import Attitude, Battery, LandedState, VehicleState

log = logging.getLogger(__name__)
M = mavlink
UINT16_MAX = 65535
FRAME_MOVED_M = 0.01  # a local-frame update further than this is logged


class TelemetryTracker:
    """Accumulates one vehicle's telemetry; ``snapshot()`` gives its VehicleState."""

    def __init__(
        self,
        sysid: int,
        world: GeoOrigin,
        emit: Callable[[FleetEvent], None],
        *,
        statustext_history: int = 20,
    ) -> None:
        self.sysid = sysid
        self.world = world
        self._emit = emit
        self.heartbeats = 0
        self.base_mode: int | None = None
        self.custom_mode: int | None = None
        self.system_status: int | None = None
        self.mode: FlightMode | None = None
        self.armed = False
        self.landed_state = LandedState.UNDEFINED
        self.battery: Battery | None = None
        self._battery_status_seen = False
        self.position_ned: Vec3 | None = None
        self.velocity_ned: Vec3 | None = None
        self._euler: tuple[float, ...] | None = None
        self._q: Quaternion | None = None
        self.home_ned: Vec3 | None = None
        self.home_alt_amsl: float | None = None
        self.frame_from_origin: LocalFrame | None = None
        self.frame_from_home: LocalFrame | None = None
        self.vehicle_time_s: float | None = None
        self.position_time_s: float | None = None
        self.texts: deque[StatusText] = deque(maxlen=statustext_history)
        self._handlers: dict[int, Callable[[MAVLinkMessage], None]] = {
            M.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
            M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._extended_sys_state,
            M.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            M.MAVLINK_MSG_ID_BATTERY_STATUS: self._battery_status,
            M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position_ned,
            M.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
            M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self._attitude_quaternion,
            M.MAVLINK_MSG_ID_HOME_POSITION: self._home_position,
            M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: self._gps_global_origin,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._timestamped,
            M.MAVLINK_MSG_ID_STATUSTEXT: self._statustext,
        }

    # -- derived --
    @property
    def local_frame(self) -> LocalFrame | None:
        """GPS_GLOBAL_ORIGIN when known, else derived from HOME_POSITION."""
        return self.frame_from_origin or self.frame_from_home

    def handles(self, msg_id: int) -> bool:
        return msg_id in self._handlers

    def handle(self, msg: MAVLinkMessage) -> bool:
        """Apply one message; True if it was telemetry this tracker uses."""
        fn = self._handlers.get(msg.get_msgId())
        if fn is None:
            return False
        fn(msg)
        return True

    def snapshot(
        self,
        *,
        connected: bool,
        link_lost: bool,
        heartbeat_age_s: float | None,
        message_age_s: float | None,
    ) -> VehicleState:
        frame = self.local_frame
        pos = vel = home = None
        if frame is not None:
            if self.position_ned is not None:
                pos = frame.position_to_world(self.position_ned)
            if self.home_ned is not None:
                home = frame.position_to_world(self.home_ned)
        if self.velocity_ned is not None:
            vel = frames.vector_to_world(self.velocity_ned)
        attitude = None
        if self._euler is not None:
            r, p, y, rs, ps, ys = self._euler
            attitude = Attitude(r, p, y, frames.yaw_to_world(y), rs, ps, ys, self._q)
        return VehicleState(
            sysid=self.sysid,
            connected=connected,
            link_lost=link_lost,
            heartbeat_age_s=heartbeat_age_s,
            message_age_s=message_age_s,
            mode=self.mode,
            custom_mode=self.custom_mode,
            base_mode=self.base_mode,
            system_status=self.system_status,
            armed=self.armed,
            landed_state=self.landed_state,
            battery=self.battery,
            position=pos,
            velocity=vel,
            attitude=attitude,
            home=home,
            home_alt_amsl=self.home_alt_amsl,
            local_frame=frame,
            position_ned=self.position_ned,
            velocity_ned=self.velocity_ned,
            vehicle_time_s=self.vehicle_time_s,
            status_texts=tuple(self.texts),
            position_time_s=self.position_time_s,
        )

    # -- handlers --
    def _heartbeat(self, m) -> None:
        if m.type == M.MAV_TYPE_GCS or m.get_srcComponent() != M.MAV_COMP_ID_AUTOPILOT1:
            return
        self.heartbeats += 1
        first = self.heartbeats == 1
        self.base_mode, self.custom_mode, self.system_status = (
            m.base_mode,
            m.custom_mode,
            m.system_status,
        )
        mode = (
            decode_custom_mode(m.custom_mode)
            if m.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            else None
        )
        armed = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        if mode != self.mode and not first:
            log.info("vehicle %d: mode %s -> %s", self.sysid, _name(self.mode), _name(mode))
            self._emit(ModeChanged(self.sysid, self.mode, mode))
        if armed != self.armed and not first:
            log.info("vehicle %d: %s", self.sysid, "armed" if armed else "disarmed")
            self._emit(ArmedChanged(self.sysid, armed))
        self.mode, self.armed = mode, armed

    def _extended_sys_state(self, m) -> None:
        try:
            new = LandedState(m.landed_state)
        except ValueError:
            new = LandedState.UNDEFINED
        if new != self.landed_state:
            if self.landed_state != LandedState.UNDEFINED:
                self._emit(LandedStateChanged(self.sysid, self.landed_state, new))
            self.landed_state = new

    def _sys_status(self, m) -> None:
        if self._battery_status_seen:
            return
        self.battery = Battery(
            voltage_v=m.voltage_battery / 1000.0 if m.voltage_battery != UINT16_MAX else None,
            current_a=m.current_battery / 100.0 if m.current_battery >= 0 else None,
            remaining=m.battery_remaining / 100.0 if m.battery_remaining >= 0 else None,
            source="SYS_STATUS",
        )

    def _battery_status(self, m) -> None:
        if m.id != 0:
            return  # the first battery is the vehicle's battery
        self._battery_status_seen = True
        cells = [v for v in m.voltages if v != UINT16_MAX]
        self.battery = Battery(
            voltage_v=sum(cells) / 1000.0 if cells else None,
            current_a=m.current_battery / 100.0 if m.current_battery >= 0 else None,
            remaining=m.battery_remaining / 100.0 if m.battery_remaining >= 0 else None,
            source="BATTERY_STATUS",
        )

    def _timestamped(self, m) -> None:
        self.vehicle_time_s = m.time_boot_ms / 1000.0

    def _local_position_ned(self, m) -> None:
        self.position_ned = (m.x, m.y, m.z)
        self.velocity_ned = (m.vx, m.vy, m.vz)
        self.vehicle_time_s = self.position_time_s = m.time_boot_ms / 1000.0

    def _attitude(self, m) -> None:
        self._euler = (m.roll, m.pitch, m.yaw, m.rollspeed, m.pitchspeed, m.yawspeed)
        self.vehicle_time_s = m.time_boot_ms / 1000.0

    def _attitude_quaternion(self, m) -> None:
        self._q = (m.q1, m.q2, m.q3, m.q4)

    def _home_position(self, m) -> None:
        lat, lon, alt = m.latitude / 1e7, m.longitude / 1e7, m.altitude / 1000.0
        self.home_ned = (m.x, m.y, m.z)
        self.home_alt_amsl = alt
        self.frame_from_home = self._replace(
            self.frame_from_home, LocalFrame.from_home(self.world, lat, lon, alt, self.home_ned)
        )

    def _gps_global_origin(self, m) -> None:
        frame = LocalFrame.from_global_origin(
            self.world, m.latitude / 1e7, m.longitude / 1e7, m.altitude / 1000.0
        )
        self.frame_from_origin = self._replace(self.frame_from_origin, frame)

    def _replace(self, old: LocalFrame | None, new: LocalFrame) -> LocalFrame:
        if old is None:
            log.info(
                "vehicle %d: local frame from %s at world (%.3f, %.3f, %.3f)",
                self.sysid,
                new.source,
                new.east,
                new.north,
                new.up,
            )
        elif old.distance_to(new) > FRAME_MOVED_M:
            log.warning(
                "vehicle %d: local frame (%s) moved %.3f m",
                self.sysid,
                new.source,
                old.distance_to(new),
            )
        return new

    def _statustext(self, m) -> None:
        text = m.text
        if isinstance(text, bytes | bytearray):
            text = text.decode("utf-8", "replace")
        text = text.split("\x00", 1)[0]
        st = StatusText(self.sysid, m.severity, text, m.get_srcComponent())
        self.texts.append(st)
        log.log(
            logging.WARNING if m.severity <= M.MAV_SEVERITY_WARNING else logging.INFO,
            "vehicle %d says [%s] %s",
            self.sysid,
            st.severity_name,
            text,
        )
        self._emit(st)


def _name(mode: FlightMode | None) -> str:
    return mode.name if mode is not None else "unknown"
