"""MAVLink messages built from the vehicle model, and the per-link stream table.

Rates are in simulation time, like PX4 SITL's streams under a speed factor.
"""

from __future__ import annotations

import math
import struct
import time
from dataclasses import dataclass, field

from protocol.constants import STANDARD_GRAVITY
from protocol.geodesy import GeoOrigin
from protocol.mavlink import MAVLinkMessage, mavlink
from protocol.px4 import FlightMode

from .commander import LandedState
from .rotation import q_conj, q_rotate, q_to_euler
from .vehicle import VehicleModel

M = mavlink

# Default stream rates (Hz, simulation time), from PX4's mavlink_main.cpp modes.
ONBOARD_RATES: dict[int, float] = {
    M.MAVLINK_MSG_ID_ATTITUDE: 100.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50.0,
    M.MAVLINK_MSG_ID_ALTITUDE: 10.0,
    M.MAVLINK_MSG_ID_SYS_STATUS: 5.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 0.1,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,  # PX4's mission manager: on change and ~1 Hz
    M.MAVLINK_MSG_ID_HIGHRES_IMU: 50.0,
    M.MAVLINK_MSG_ID_ORBIT_EXECUTION_STATUS: 2.0,  # sent only while orbiting
}
NORMAL_RATES: dict[int, float] = {
    M.MAVLINK_MSG_ID_ATTITUDE: 15.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
    M.MAVLINK_MSG_ID_ALTITUDE: 1.0,
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 1.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 0.1,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    M.MAVLINK_MSG_ID_ORBIT_EXECUTION_STATUS: 2.0,  # sent only while orbiting
}
HEARTBEAT_INTERVAL_S = 1.0
# The earth's field at PX4's SITL home (Zurich), NED, gauss: 0.49 G, inclination 63 deg.
_MAG_NED_GAUSS = (0.216, 0.010, 0.431)
_MANUAL_INPUT_MODES = (FlightMode.POSCTL, FlightMode.ALTCTL, FlightMode.STABILIZED)

_SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_GPS
    | M.MAV_SYS_STATUS_AHRS
    | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | M.MAV_SYS_STATUS_SENSOR_BATTERY
)

CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)
FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255  # 1.15.0 release

# PROTOCOL_VERSION (300) is in MAVLink's minimal.xml but not in pymavlink's common
# dialect, so it is defined here (id, CRC extra 217 and wire layout of the XML).
MAVLINK_MSG_ID_PROTOCOL_VERSION = 300
PROTOCOL_VERSION_CRC_EXTRA = 217
# PX4 (Mavlink::send_protocol_version) answers version 200, min 100, max 200, a zero spec
# hash (PX4 has a TODO there) and 8 bytes of its mavlink library's git hash; the
# emulator sends a fixed stand-in for the latter (it is informative only).
LIBRARY_VERSION_HASH = bytes.fromhex("5ed32cee2eb03b7f")


class ProtocolVersionMessage(M.MAVLink_message):  # type: ignore[name-defined]
    """MAVLink PROTOCOL_VERSION (300), which this pymavlink's common dialect lacks."""

    id = MAVLINK_MSG_ID_PROTOCOL_VERSION
    msgname = "PROTOCOL_VERSION"
    fieldnames = [
        "version",
        "min_version",
        "max_version",
        "spec_version_hash",
        "library_version_hash",
    ]
    crc_extra = PROTOCOL_VERSION_CRC_EXTRA
    unpacker = struct.Struct("<HHH8s8s")

    def __init__(self, version: int, min_version: int, max_version: int, spec: bytes, lib: bytes):
        M.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self.version, self.min_version, self.max_version = version, min_version, max_version
        self.spec_version_hash, self.library_version_hash = spec, lib

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(
            self.version,
            self.min_version,
            self.max_version,
            self.spec_version_hash,
            self.library_version_hash,
        )
        return self._pack(mav, self.crc_extra, payload, force_mavlink1=force_mavlink1)


@dataclass
class StreamTable:
    """Which message goes out how often on one link; SET_MESSAGE_INTERVAL edits it."""

    defaults: dict[int, float]
    intervals: dict[int, float] = field(default_factory=dict)  # s; inf = off
    next_due: dict[int, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for msg_id, hz in self.defaults.items():
            self.intervals[msg_id] = 1.0 / hz
        self._earliest = -math.inf  # no message is due before this (a 250 Hz fast path)

    def set_interval_us(self, msg_id: int, interval_us: float) -> bool:
        """MAVLink semantics: -1 stops, 0 restores the default, else microseconds."""
        if interval_us == -1:
            self.intervals[msg_id] = math.inf
        elif interval_us == 0:
            hz = self.defaults.get(msg_id)
            if hz is None:
                self.intervals.pop(msg_id, None)
            else:
                self.intervals[msg_id] = 1.0 / hz
        elif interval_us > 0:
            self.intervals[msg_id] = max(interval_us * 1e-6, 1e-3)
        else:
            return False
        self.next_due.pop(msg_id, None)
        self._earliest = -math.inf
        return True

    def interval_us(self, msg_id: int) -> float:
        iv = self.intervals.get(msg_id, math.inf)
        return -1.0 if math.isinf(iv) else iv * 1e6

    def due(self, now: float) -> list[int]:
        if now < self._earliest:
            return []
        out = []
        earliest = math.inf
        for msg_id, iv in self.intervals.items():
            if math.isinf(iv):
                continue
            nd = self.next_due.get(msg_id, now)
            if now >= nd:
                out.append(msg_id)
                # Advance on a fixed grid; skip missed slots instead of bursting.
                nxt = nd + iv
                nd = nxt if nxt > now else now + iv
                self.next_due[msg_id] = nd
            earliest = min(earliest, nd)
        self._earliest = earliest
        return out


class TelemetryBuilder:
    """Encodes the vehicle's state as PX4 would report it."""

    def __init__(
        self, vehicle: VehicleModel, sysid: int, origin: GeoOrigin, home_en: tuple[float, float]
    ) -> None:
        self.v = vehicle
        self.sysid = sysid
        self.origin = origin
        self.home_en = home_en  # spawn point in world ENU (east, north), m
        self.uid = 0x55AA000000000000 | sysid
        self._builders = {
            M.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat,
            M.MAVLINK_MSG_ID_SYS_STATUS: self.sys_status,
            M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self.extended_sys_state,
            M.MAVLINK_MSG_ID_ATTITUDE: self.attitude,
            M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self.attitude_quaternion,
            M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self.local_position_ned,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self.global_position_int,
            M.MAVLINK_MSG_ID_GPS_RAW_INT: self.gps_raw_int,
            M.MAVLINK_MSG_ID_ALTITUDE: self.altitude,
            M.MAVLINK_MSG_ID_BATTERY_STATUS: self.battery_status,
            M.MAVLINK_MSG_ID_HOME_POSITION: self.home_position,
            M.MAVLINK_MSG_ID_SYSTEM_TIME: self.system_time,
            M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: self.gps_global_origin,
            M.MAVLINK_MSG_ID_VFR_HUD: self.vfr_hud,
            M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self.autopilot_version,
            MAVLINK_MSG_ID_PROTOCOL_VERSION: self.protocol_version,
            M.MAVLINK_MSG_ID_MISSION_CURRENT: self.mission_current,
            M.MAVLINK_MSG_ID_HIGHRES_IMU: self.highres_imu,
            M.MAVLINK_MSG_ID_ORBIT_EXECUTION_STATUS: self.orbit_execution_status,
        }

    def can_build(self, msg_id: int) -> bool:
        return msg_id in self._builders

    def build(self, msg_id: int) -> MAVLinkMessage | None:
        """The message, or None when PX4 would have nothing to send now (no GPS, say)."""
        return self._builders[msg_id]()

    # -- helpers --
    def _boot_ms(self) -> int:
        return int(self.v.now * 1000.0) & 0xFFFFFFFF

    def _usec(self) -> int:
        return int(self.v.now * 1e6)

    def world_of_local(self, x: float, y: float) -> tuple[float, float]:
        """Local NED (x north, y east) -> world (north, east) around the origin."""
        return self.home_en[1] + x, self.home_en[0] + y

    def _latlon_e7(self, x: float, y: float) -> tuple[int, int]:
        n, e = self.world_of_local(x, y)
        lat, lon = self.origin.reproject(n, e)
        return int(round(lat * 1e7)), int(round(lon * 1e7))

    # -- messages --
    def heartbeat(self) -> MAVLinkMessage:
        c = self.v.commander
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if c.armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        if c.mode in _MANUAL_INPUT_MODES:
            # PX4 (get_mavlink_mode_state): manual input, stabilized; Position also guided.
            base |= M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
            if c.mode == FlightMode.POSCTL:
                base |= M.MAV_MODE_FLAG_GUIDED_ENABLED
        elif c.mode.is_auto_or_offboard or c.mode == FlightMode.ORBIT:
            base |= (
                M.MAV_MODE_FLAG_AUTO_ENABLED
                | M.MAV_MODE_FLAG_GUIDED_ENABLED
                | M.MAV_MODE_FLAG_STABILIZE_ENABLED
            )
        if c.terminated:
            status = M.MAV_STATE_EMERGENCY
        elif c.armed and c.failsafe:
            status = M.MAV_STATE_CRITICAL
        elif c.armed:
            status = M.MAV_STATE_ACTIVE
        else:
            status = M.MAV_STATE_STANDBY
        return M.MAVLink_heartbeat_message(
            M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, base, int(c.mode), status, 3
        )

    def sys_status(self) -> MAVLinkMessage:
        health = _SENSORS
        if self.v.commander.failures.gps_off:
            health &= ~M.MAV_SYS_STATUS_SENSOR_GPS
        if not self.v.commander.terminated:
            health |= M.MAV_SYS_STATUS_PREARM_CHECK
        present = _SENSORS | M.MAV_SYS_STATUS_PREARM_CHECK
        b = self.v.battery
        return M.MAVLink_sys_status_message(
            present,
            present,
            health,
            200,
            int(b.voltage_v * 1000),
            int(b.current_a * 100),
            int(round(b.remaining * 100)),
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def extended_sys_state(self) -> MAVLinkMessage:
        return M.MAVLink_extended_sys_state_message(
            M.MAV_VTOL_STATE_UNDEFINED, self.v.commander.landed_state
        )

    def attitude(self) -> MAVLinkMessage:
        s = self.v.state
        r, p, y = q_to_euler(s.attitude)
        return M.MAVLink_attitude_message(self._boot_ms(), r, p, y, *s.rates)

    def attitude_quaternion(self) -> MAVLinkMessage:
        s = self.v.state
        return M.MAVLink_attitude_quaternion_message(
            self._boot_ms(), *s.attitude, *s.rates, [0.0, 0.0, 0.0, 0.0]
        )

    def local_position_ned(self) -> MAVLinkMessage:
        s = self.v.state
        return M.MAVLink_local_position_ned_message(self._boot_ms(), *s.position, *s.velocity)

    def global_position_int(self) -> MAVLinkMessage | None:
        if self.v.commander.failures.gps_off:
            return None  # PX4's EKF publishes no global position without GPS
        s = self.v.state
        lat, lon = self._latlon_e7(s.position[0], s.position[1])
        alt_mm = int(round((self.origin.alt_m - s.position[2]) * 1000))
        rel_mm = int(round((self.v.commander.home[2] - s.position[2]) * 1000))
        vx, vy, vz = (int(round(c * 100)) for c in s.velocity)
        hdg = int(round(math.degrees(q_to_euler(s.attitude)[2]) % 360 * 100)) % 36000
        return M.MAVLink_global_position_int_message(
            self._boot_ms(), lat, lon, alt_mm, rel_mm, vx, vy, vz, hdg
        )

    def gps_raw_int(self) -> MAVLinkMessage | None:
        if self.v.commander.failures.gps_off:
            return None  # the receiver is off: nothing is published, nothing sent
        s = self.v.state
        lat, lon = self._latlon_e7(s.position[0], s.position[1])
        alt_mm = int(round((self.origin.alt_m - s.position[2]) * 1000))
        vel = int(round(math.hypot(s.velocity[0], s.velocity[1]) * 100))
        cog = int(round(math.degrees(math.atan2(s.velocity[1], s.velocity[0])) % 360 * 100)) % 36000
        return M.MAVLink_gps_raw_int_message(
            self._usec(),
            M.GPS_FIX_TYPE_3D_FIX,
            lat,
            lon,
            alt_mm,
            70,
            90,
            vel,
            cog,
            14,
            alt_mm,
            300,
            400,
            200,
            500,
            0,
        )

    def altitude(self) -> MAVLinkMessage:
        s = self.v.state
        amsl = self.origin.alt_m - s.position[2]
        rel = self.v.commander.home[2] - s.position[2]
        return M.MAVLink_altitude_message(
            self._usec(), amsl, amsl, -s.position[2], rel, math.nan, -s.position[2]
        )

    def battery_status(self) -> MAVLinkMessage:
        b = self.v.battery
        cell_mv = int(b.cell_voltage_v * 1000)
        cells = [cell_mv] * b.cells + [65535] * (10 - b.cells)
        return M.MAVLink_battery_status_message(
            0,
            M.MAV_BATTERY_FUNCTION_ALL,
            M.MAV_BATTERY_TYPE_LIPO,
            32767,
            cells,
            int(b.current_a * 100),
            int(b.consumed_mah),
            -1,
            int(round(b.remaining * 100)),
            0,
            M.MAV_BATTERY_CHARGE_STATE_OK,
            [0, 0, 0, 0],
            0,
            0,
        )

    def home_position(self) -> MAVLinkMessage:
        h = self.v.commander.home
        lat, lon = self._latlon_e7(h[0], h[1])
        alt_mm = int(round((self.origin.alt_m - h[2]) * 1000))
        return M.MAVLink_home_position_message(
            lat, lon, alt_mm, h[0], h[1], h[2], [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, self._usec()
        )

    def gps_global_origin(self) -> MAVLinkMessage:
        lat, lon = self._latlon_e7(0.0, 0.0)
        return M.MAVLink_gps_global_origin_message(
            lat, lon, int(round(self.origin.alt_m * 1000)), self._usec()
        )

    def system_time(self) -> MAVLinkMessage:
        return M.MAVLink_system_time_message(int(time.time() * 1e6), self._boot_ms())

    def vfr_hud(self) -> MAVLinkMessage:
        s = self.v.state
        speed = math.hypot(s.velocity[0], s.velocity[1])
        hdg = int(math.degrees(q_to_euler(s.attitude)[2]) % 360)
        thr = int(round(self.v.thrust_cmd * 100))
        return M.MAVLink_vfr_hud_message(
            speed, speed, hdg, thr, self.origin.alt_m - s.position[2], -s.velocity[2]
        )

    def autopilot_version(self) -> MAVLinkMessage:
        return M.MAVLink_autopilot_version_message(
            CAPABILITIES,
            FLIGHT_SW_VERSION,
            0,
            0,
            0,
            [0] * 8,
            [0] * 8,
            [0] * 8,
            0x26AC,
            0x0016,
            self.uid,
            list(self.uid.to_bytes(8, "little")) + [0] * 10,
        )

    def mission_current(self) -> MAVLinkMessage:
        c = self.v.commander
        run = c.mission
        total = len(run.plan)
        if total == 0:
            state = M.MISSION_STATE_NO_MISSION
        elif run.finished:
            state = M.MISSION_STATE_COMPLETE
        elif c.mode == FlightMode.MISSION and c.armed:
            state = M.MISSION_STATE_ACTIVE
        elif run.current > 0:
            state = M.MISSION_STATE_PAUSED
        else:
            state = M.MISSION_STATE_NOT_STARTED
        seq = min(run.current, max(total - 1, 0))
        return M.MAVLink_mission_current_message(
            seq, total, state, 1 if c.mode == FlightMode.MISSION else 0
        )

    def mission_events(self) -> list[MAVLinkMessage]:
        """MISSION_ITEM_REACHED and MISSION_CURRENT as they happen (sent on every link)."""
        out = []
        for kind, seq in self.v.commander.mission.take_events():
            if kind == "reached":
                out.append(M.MAVLink_mission_item_reached_message(seq))
            elif self.v.commander.mission.plan:
                out.append(self.mission_current())
        return out

    def highres_imu(self) -> MAVLinkMessage:
        """What the IMU, magnetometer and barometer would measure (SI units, body FRD)."""
        s = self.v.state
        a = s.acceleration
        if s.on_ground:
            a = (0.0, 0.0, 0.0)
        f_ned = (a[0], a[1], a[2] - STANDARD_GRAVITY)  # specific force: what an IMU feels
        qc = q_conj(s.attitude)
        acc = q_rotate(qc, f_ned)
        mag = q_rotate(qc, _MAG_NED_GAUSS)
        amsl = self.origin.alt_m - s.position[2]
        pressure = 1013.25 * (1.0 - 2.25577e-5 * amsl) ** 5.25588
        temperature = 15.0 - 0.0065 * amsl
        return M.MAVLink_highres_imu_message(
            self._usec(),
            *acc,
            *s.rates,
            *mag,
            pressure,
            0.0,
            amsl,
            temperature,
            0x1FFF,
            0,
        )

    def orbit_execution_status(self) -> MAVLinkMessage | None:
        c = self.v.commander
        if c.mode != FlightMode.ORBIT:
            return None
        o = c.orbit
        lat, lon = self._latlon_e7(*o.center)
        return M.MAVLink_orbit_execution_status_message(
            self._usec(),
            math.copysign(o.radius, o.velocity),
            M.MAV_FRAME_GLOBAL,
            lat,
            lon,
            self.origin.alt_m - o.z,
        )

    def protocol_version(self) -> MAVLinkMessage:
        return ProtocolVersionMessage(200, 100, 200, bytes(8), LIBRARY_VERSION_HASH)

    def statustext(self, severity: int, text: str) -> MAVLinkMessage:
        return M.MAVLink_statustext_message(severity, text[:50].encode(), 0, 0)


__all__ = ["LandedState", "NORMAL_RATES", "ONBOARD_RATES", "StreamTable", "TelemetryBuilder"]
