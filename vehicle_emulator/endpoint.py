"""The vehicle's MAVLink side: UDP links, input validation and message handling.

Two links as in PX4 SITL (offboard/API and GCS). Each answers whatever
address it last heard a valid frame from. Anything malformed, foreign or out
of range is dropped and counted, never applied and never fatal.
"""

from __future__ import annotations

import logging
import math
import socket
import time
from collections import Counter, deque

from protocol.geodesy import GeoOrigin
from protocol.mavlink import MAVLinkMessage, mavlink
from protocol.mavsign import enable_outgoing, prepare_send
from protocol.px4 import decode_custom_mode

from . import commander as cmdr
from .control import AttitudeSetpoint, RatesSetpoint, TrajectorySetpoint
from .failures import clears_link_failure
from .mission import MissionProtocol
from .params import ParamError, decode_bytewise, encode_bytewise
from .rotation import q_normalized, q_to_euler
from .signing import VehicleSigning
from .telemetry import MAVLINK_MSG_ID_PROTOCOL_VERSION, StreamTable, TelemetryBuilder
from .vehicle import VehicleModel

log = logging.getLogger(__name__)
M = mavlink
NAN = math.nan

# SET_POSITION_TARGET_LOCAL_NED type_mask bits (1 = ignore).
_POS = (
    M.POSITION_TARGET_TYPEMASK_X_IGNORE,
    M.POSITION_TARGET_TYPEMASK_Y_IGNORE,
    M.POSITION_TARGET_TYPEMASK_Z_IGNORE,
)
_VEL = (
    M.POSITION_TARGET_TYPEMASK_VX_IGNORE,
    M.POSITION_TARGET_TYPEMASK_VY_IGNORE,
    M.POSITION_TARGET_TYPEMASK_VZ_IGNORE,
)
_ACC = (
    M.POSITION_TARGET_TYPEMASK_AX_IGNORE,
    M.POSITION_TARGET_TYPEMASK_AY_IGNORE,
    M.POSITION_TARGET_TYPEMASK_AZ_IGNORE,
)
_FORCE = M.POSITION_TARGET_TYPEMASK_FORCE_SET
_YAW = M.POSITION_TARGET_TYPEMASK_YAW_IGNORE
_YAW_RATE = M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
# SET_ATTITUDE_TARGET type_mask bits (1 = ignore).
_BODY_RATES = (
    M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE,
    M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE,
    M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
)
_THRUST = M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
_ATTITUDE = M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
_MAX_POS_M = 1.0e4
_MAX_VEL = 50.0
_MAX_ACC = 50.0
_MAX_RATE = 20.0


_RELATIVE_ALT_FRAMES = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
_AMSL_FRAMES = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT)
_POSITION_COMMANDS = (M.MAV_CMD_DO_REPOSITION, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_DO_ORBIT)
# Sent when asked (REQUEST_MESSAGE), never streamed: PX4 has no stream for these.
_ON_REQUEST_ONLY = (M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, MAVLINK_MSG_ID_PROTOCOL_VERSION)

SUMMARY_INTERVAL_S = 10.0  # wall s between a link's "dropped ..." summary lines
# What Link.drop counts (and the summary line sums up).
DROP_KINDS = (
    "bad_frame",
    "unknown_msg",
    "unsigned",
    "bad_signature",
    "replay",
    "stale",
    "streams_full",
    "foreign",
    "rejected",
    "handler_error",
    "rate_limited",
    "param_refused",
)
PARAM_LIST_HOLDOFF_S = 5.0  # wall s: a peer's repeated PARAM_REQUEST_LIST is answered once
PARAMS_PER_STEP = 2  # PARAM_VALUEs per 250 Hz step: a 314-entry list in 0.63 s
PARAM_LIST_MAX_PEERS = 4  # full lists per link per holdoff, whoever asks
# A GCS or companion says hello with a HEARTBEAT of one of these types.
_CLIENT_TYPES = (M.MAV_TYPE_GCS, M.MAV_TYPE_ONBOARD_CONTROLLER)


class Rejected(ValueError):
    """An input that is well formed MAVLink but must not be applied."""


class Link:
    """One UDP MAVLink link of the vehicle.

    Telemetry goes to ``remote``: the address of the last valid frame addressed to
    this vehicle (see :meth:`MessageHandler.handle`), never merely the last datagram,
    so garbage or frames for another system cannot pull it away. Replies to a
    request go to whoever asked (``reply_to`` while a frame is being handled).
    With signing on, only frames with a good signature count at all.
    Malformed and refused frames are counted in ``stats``; the first of each kind
    logs one line, later ones are summed up every ``SUMMARY_INTERVAL_S``.
    """

    def __init__(
        self,
        name: str,
        sock: socket.socket,
        remote: tuple[str, int],
        sysid: int,
        streams: StreamTable,
        compid: int = M.MAV_COMP_ID_AUTOPILOT1,
        *,
        signing: VehicleSigning | None = None,
        link_id: int = 0,
    ) -> None:
        self.name = name
        self.sock = sock
        self.remote = remote
        self.sysid = sysid
        self.streams = streams
        self.compid = compid
        self.stats: Counter = Counter()
        self.bytes_in = 0
        self.bytes_out = 0
        self.reply_to: tuple[str, int] | None = None
        self.signing = signing or VehicleSigning()
        self.link_id = link_id
        self.muted = False  # an injected MAVLink signal failure: nothing goes out
        self.param_queue: deque[str] = deque()  # a PARAM_REQUEST_LIST being answered
        self.mav = M.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        self.mav.robust_parsing = True
        self._parser = M.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        self._parser.robust_parsing = True
        self._logged: set[str] = set()
        self._summary_at = time.monotonic() + SUMMARY_INTERVAL_S
        self._summarized: Counter = Counter()
        self.signing.on_key(lambda key: enable_outgoing(self.mav, key, self.link_id))

    def send(self, msg: MAVLinkMessage | None) -> None:
        if msg is None or self.muted:  # None: nothing to report now (e.g. no GPS)
            return
        prepare_send(self.mav)
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256  # pack() alone leaves the sequence at 0
        try:
            self.sock.sendto(buf, self.reply_to or self.remote)
            self.stats["tx"] += 1
            self.bytes_out += len(buf)
        except OSError:
            # Nobody listening yet (ICMP port unreachable) or buffer full: UDP drops.
            self.stats["tx_error"] += 1

    def retarget(self, addr: tuple[str, int]) -> None:
        if addr != self.remote:
            if self.stats["retarget"] < 3:  # a handful of lines; the count says the rest
                log.info("%s link: telemetry now to %s:%d", self.name, *addr)
            self.stats["retarget"] += 1
            self.remote = addr

    def drop(self, kind: str, detail: str = "") -> None:
        """Count one refused or malformed frame; the first of its kind logs one line."""
        self.stats[kind] += 1
        if kind not in self._logged:
            self._logged.add(kind)
            log.warning(
                "%s link: dropped a frame (%s%s); further ones are counted",
                self.name,
                kind,
                f": {detail}" if detail else "",
            )

    def summarize(self, now: float | None = None) -> None:
        """Every SUMMARY_INTERVAL_S: one line with what was dropped since the last one."""
        now = time.monotonic() if now is None else now
        if now < self._summary_at:
            return
        self._summary_at = now + SUMMARY_INTERVAL_S
        new = {k: self.stats[k] - self._summarized[k] for k in DROP_KINDS if self.stats[k]}
        new = {k: n for k, n in new.items() if n > 0}
        if new:
            log.warning(
                "%s link: dropped in the last %.0f s: %s",
                self.name,
                SUMMARY_INTERVAL_S,
                ", ".join(f"{k} {n}" for k, n in sorted(new.items())),
            )
            self._summarized.update(new)

    def parse(self, data: bytes, addr: tuple[str, int]) -> list[MAVLinkMessage]:
        """Admitted frames of one datagram (a datagram never carries over into the next).

        Parsing never re-targets the link: the handler does, for a frame addressed here.
        """
        self.bytes_in += len(data)
        try:
            msgs = self._parser.parse_buffer(data) or []
        except Exception as e:  # pymavlink raises on some malformed frames despite robust parsing
            msgs = []
            self.drop("bad_frame", type(e).__name__)
        p = self._parser
        partial = len(p.buf) > p.buf_index
        p.buf = bytearray()
        p.buf_index = 0
        p.expected_length = M.HEADER_LEN_V1 + 2
        p.have_prefix_error = False
        if partial or (not msgs and data):
            self.drop("bad_frame", "truncated")  # pymavlink reports nothing for these
        good = []
        for m in msgs:
            t = m.get_type()
            if t == "BAD_DATA":
                self.drop("bad_frame", str(getattr(m, "reason", ""))[:60])
                continue
            if t.startswith("UNKNOWN"):
                self.drop("unknown_msg", t)
                continue
            verdict = self.signing.admit(m)
            if verdict not in ("open", "ok", "unsigned_allowed"):
                self.drop(verdict, f"{t} from {m.get_srcSystem()}/{m.get_srcComponent()}")
                continue
            m._uav_authenticated = verdict != "unsigned_allowed"
            good.append(m)
        self.stats["rx"] += len(good)
        return good


class MessageHandler:
    """Applies incoming MAVLink to the vehicle model and answers on the asking link."""

    def __init__(
        self,
        vehicle: VehicleModel,
        telemetry: TelemetryBuilder,
        origin: GeoOrigin,
        home_en: tuple[float, float],
        sysid: int,
    ) -> None:
        self.v = vehicle
        self.tm = telemetry
        self.origin = origin
        self.home_en = home_en
        self.sysid = sysid
        self.compid = M.MAV_COMP_ID_AUTOPILOT1
        self.rejected: Counter = Counter()
        self.links: list[Link] = []  # all of the vehicle's links (set by the process)
        self._param_lists: dict[str, dict[tuple[str, int], float]] = {}  # link -> peer -> wall s
        self.missions = MissionProtocol(
            self._latlon_to_local,
            origin.alt_m,
            vehicle.commander.mission,
            vehicle.commander.say,
            fence=vehicle.commander.geofence,
        )

    def _latlon_to_local(self, lat: float, lon: float) -> tuple[float, float]:
        north, east = self.origin.project(lat, lon)
        return north - self.home_en[1], east - self.home_en[0]

    # -- entry point --
    def handle(
        self, link: Link, msg: MAVLinkMessage, addr: tuple[str, int] | None = None
    ) -> None:
        """Apply one admitted frame; ``addr`` is its sender.

        A valid frame addressed to this vehicle (target system 0 or ours, for messages
        with a target; a HEARTBEAT from a GCS or companion) that was not refused moves
        the link's telemetry to its sender. Nothing else does: not garbage, not a frame
        for another system, not a rejected one, not one let through unsigned.
        """
        t = msg.get_type()
        if self.v.commander.failures.link_down and not clears_link_failure(msg):
            link.stats["link_failure"] += 1  # injected MAVLink signal loss: not heard
            return
        if msg.get_srcSystem() == self.sysid or not self._for_us(msg):
            link.stats["foreign"] += 1  # normal on a shared network: counted, not logged
            return
        fn = getattr(self, "on_" + t.lower(), None)
        ok = True
        if fn is not None:
            link.reply_to = addr
            try:
                fn(link, msg)
            except Rejected as e:
                ok = False
                self.rejected[t] += 1
                link.stats["rejected"] += 1
                log.debug("rejected %s: %s", t, e)
            except Exception as e:  # never let one message take the vehicle down
                ok = False
                self.rejected[t] += 1
                link.drop("handler_error", f"{t}: {type(e).__name__}: {e}")
                log.debug("error handling %s", t, exc_info=True)
            finally:
                link.reply_to = None
        if ok and addr is not None and getattr(msg, "_uav_authenticated", True):
            if self._addressed(msg):
                link.retarget(addr)

    def _addressed(self, msg: MAVLinkMessage) -> bool:
        if getattr(msg, "target_system", None) is not None:
            return True  # _for_us: 0 or our sysid
        if msg.get_msgId() == M.MAVLINK_MSG_ID_HEARTBEAT:
            return msg.type in _CLIENT_TYPES and msg.autopilot == M.MAV_AUTOPILOT_INVALID
        return False

    def on_setup_signing(self, link: Link, m) -> None:
        outcome = link.signing.setup_signing(link.name, m, self.sysid)
        if outcome != "accepted":
            raise Rejected(f"SETUP_SIGNING {outcome}")
        log.warning(
            "%s link: signing key set by SETUP_SIGNING from %d/%d; unsigned frames are now refused",
            link.name,
            m.get_srcSystem(),
            m.get_srcComponent(),
        )

    def _for_us(self, msg: MAVLinkMessage) -> bool:
        ts = getattr(msg, "target_system", None)
        if ts is not None and ts not in (0, self.sysid):
            return False
        tc = getattr(msg, "target_component", None)
        return tc is None or tc in (0, self.compid)

    # -- simple protocol services --
    def on_ping(self, link: Link, m) -> None:
        if m.target_system == 0:  # a request; answers have our id as target
            link.send(
                M.MAVLink_ping_message(m.time_usec, m.seq, m.get_srcSystem(), m.get_srcComponent())
            )

    def on_timesync(self, link: Link, m) -> None:
        if m.tc1 == 0:
            link.send(
                M.MAVLink_timesync_message(int(self.v.now * 1e9), m.ts1)
            )

    # -- missions (vehicle_emulator.mission) --
    def _mission_reply(self, link: Link, msgs: list) -> None:
        for msg in msgs:
            link.send(msg)

    @staticmethod
    def _partner(m) -> tuple[int, int]:
        return (m.get_srcSystem(), m.get_srcComponent())

    def on_mission_request_list(self, link: Link, m) -> None:
        mt = getattr(m, "mission_type", 0)
        self._mission_reply(link, self.missions.on_request_list(self._partner(m), mt))

    def on_mission_count(self, link: Link, m) -> None:
        mt = getattr(m, "mission_type", 0)
        self._mission_reply(link, self.missions.on_count(self._partner(m), m.count, mt))

    def on_mission_item_int(self, link: Link, m) -> None:
        self._mission_reply(link, self.missions.on_item(self._partner(m), m, True))

    def on_mission_item(self, link: Link, m) -> None:
        self._mission_reply(link, self.missions.on_item(self._partner(m), m, False))

    def on_mission_request_int(self, link: Link, m) -> None:
        mt = getattr(m, "mission_type", 0)
        self._mission_reply(link, self.missions.on_request(self._partner(m), m.seq, mt, True))

    def on_mission_request(self, link: Link, m) -> None:
        mt = getattr(m, "mission_type", 0)
        self._mission_reply(link, self.missions.on_request(self._partner(m), m.seq, mt, False))

    def on_mission_clear_all(self, link: Link, m) -> None:
        mt = getattr(m, "mission_type", 0)
        self._mission_reply(link, self.missions.on_clear(self._partner(m), mt))

    def on_mission_set_current(self, link: Link, m) -> None:
        if not self.missions.on_set_current(m.seq):
            raise Rejected(f"mission item {m.seq} does not exist")

    # -- parameters --
    def _param_value(self, name: str) -> MAVLinkMessage:
        p = self.v.params
        spec = p.spec(name)
        return M.MAVLink_param_value_message(
            name.encode(), encode_bytewise(p[name], spec.type), spec.type, len(p), p.index(name)
        )

    def on_param_request_list(self, link: Link, m) -> None:
        # ~115 PARAM_VALUEs answer one ~20-byte request: a repeated request from the same
        # peer within PARAM_LIST_HOLDOFF_S is dropped, and a link sends at most
        # PARAM_LIST_MAX_PEERS lists per holdoff, so a flood cannot amplify.
        peer = link.reply_to or link.remote
        now = time.monotonic()
        recent = self._param_lists.setdefault(link.name, {})
        for k in [k for k, t0 in recent.items() if now - t0 >= PARAM_LIST_HOLDOFF_S]:
            del recent[k]
        if peer in recent or len(recent) >= PARAM_LIST_MAX_PEERS:
            link.drop("rate_limited", f"PARAM_REQUEST_LIST again within {PARAM_LIST_HOLDOFF_S:g} s")
            return
        recent[peer] = now
        # Paced, as PX4 streams its list: a burst of 300 datagrams overruns a client's
        # receive buffer (about 200 small datagrams on Linux) and the list has gaps.
        link.param_queue.clear()
        link.param_queue.extend(self.v.params.names())

    def pump_params(self, link: Link) -> None:
        """Send the next few PARAM_VALUEs of a list being answered (once per step)."""
        for _ in range(PARAMS_PER_STEP):
            if not link.param_queue:
                return
            link.send(self._param_value(link.param_queue.popleft()))

    def on_param_request_read(self, link: Link, m) -> None:
        p = self.v.params
        if m.param_index >= 0:
            if m.param_index >= len(p):
                raise Rejected(f"param index {m.param_index} out of range")
            name = p.name_at(m.param_index)
        else:
            name = _param_name(m.param_id)
        try:
            link.send(self._param_value(name))
        except ParamError as e:
            raise Rejected(str(e)) from None

    def on_param_set(self, link: Link, m) -> None:
        name = _param_name(m.param_id)
        try:
            spec = self.v.params.spec(name)
        except ParamError as e:
            raise Rejected(str(e)) from None
        value = (
            decode_bytewise(m.param_value, m.param_type)
            if m.param_type == spec.type
            else float(m.param_value)
        )
        try:
            self.v.set_param(name, value)
        except ParamError as e:
            link.drop("param_refused", f"PARAM_SET {e}")
            link.send(self.tm.statustext(M.MAV_SEVERITY_WARNING, f"param {name} refused"))
        # Always answer with what is stored: the client sees success or refusal. Like PX4,
        # every other link hears of the change too, so all connected GCSs stay in sync.
        answer = self._param_value(name)
        for other in self.links or [link]:
            if other is not link:
                other.send(answer)
        link.send(answer)

    # -- setpoints --
    def on_set_position_target_local_ned(self, link: Link, m) -> None:
        self.v.offboard_setpoint(self._trajectory_setpoint(m))

    def _trajectory_setpoint(self, m) -> TrajectorySetpoint:
        mask = m.type_mask
        if mask & _FORCE:
            raise Rejected("force setpoints are not supported")
        if m.coordinate_frame not in (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_NED):
            raise Rejected(f"frame {m.coordinate_frame} not supported")
        pos = _vector(mask, _POS, (m.x, m.y, m.z), _MAX_POS_M, "position")
        vel = _vector(mask, _VEL, (m.vx, m.vy, m.vz), _MAX_VEL, "velocity")
        acc = _vector(mask, _ACC, (m.afx, m.afy, m.afz), _MAX_ACC, "acceleration")
        yaw = NAN if mask & _YAW else _checked(m.yaw, 4 * math.pi, "yaw")
        yaw_rate = NAN if mask & _YAW_RATE else _checked(m.yaw_rate, _MAX_RATE, "yaw rate")
        if all(math.isnan(c) for c in pos + vel + acc) and math.isnan(yaw) and math.isnan(yaw_rate):
            raise Rejected("setpoint ignores every field")
        if m.coordinate_frame == M.MAV_FRAME_BODY_NED:
            s = self.v.state
            psi = q_to_euler(s.attitude)[2]
            pos = _rotate_yaw(pos, psi)
            if not math.isnan(pos[2]):
                pos = (pos[0] + s.position[0], pos[1] + s.position[1], pos[2] + s.position[2])
            elif not math.isnan(pos[0]):
                pos = (pos[0] + s.position[0], pos[1] + s.position[1], NAN)
            vel, acc = _rotate_yaw(vel, psi), _rotate_yaw(acc, psi)
            if not math.isnan(yaw):
                yaw += psi
        return TrajectorySetpoint(pos, vel, acc, yaw, yaw_rate)

    def on_set_attitude_target(self, link: Link, m) -> None:
        mask = m.type_mask
        if mask & _THRUST:
            raise Rejected("attitude setpoint without thrust")
        thrust = m.thrust
        if not (math.isfinite(thrust) and 0.0 <= thrust <= 1.0):
            raise Rejected(f"thrust {thrust} outside [0, 1]")
        rates = tuple(
            0.0 if mask & bit else _checked(r, _MAX_RATE, "body rate")
            for bit, r in zip(
                _BODY_RATES, (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate), strict=True
            )
        )
        if mask & _ATTITUDE:
            roll, pitch, yaw = rates
            self.v.offboard_setpoint(RatesSetpoint((roll, pitch, yaw), thrust))
            return
        q = tuple(m.q)
        if not all(math.isfinite(c) for c in q):
            raise Rejected("attitude quaternion not finite")
        n = math.sqrt(sum(c * c for c in q))
        if not 0.9 <= n <= 1.1:
            raise Rejected(f"attitude quaternion norm {n:.3f}")
        yawspeed = NAN if mask & _BODY_RATES[2] else rates[2]
        self.v.offboard_setpoint(AttitudeSetpoint(q_normalized(q), thrust, yawspeed))

    def on_manual_control(self, link: Link, m) -> None:
        if m.target not in (0, self.sysid):
            return
        self.v.commander.manual_input(self.v.now, m.x, m.y, m.z, m.r)

    def on_follow_target(self, link: Link, m) -> None:
        if not m.est_capabilities & 1:  # PX4 takes only reports with a position
            return
        lat, lon = m.lat / 1e7, m.lon / 1e7
        if not (-90 <= lat <= 90 and -180 <= lon <= 180 and math.isfinite(m.alt)):
            raise Rejected("FOLLOW_TARGET position out of range")
        x, y = self._latlon_to_local(lat, lon)
        vel = tuple(m.vel) if m.est_capabilities & 2 else None
        if vel is not None and not all(math.isfinite(c) and abs(c) < _MAX_VEL for c in vel):
            raise Rejected("FOLLOW_TARGET velocity out of range")
        z = self.origin.alt_m - m.alt
        self.v.commander.follow.receive(self.v.now, (x, y, z), vel, self.v.params)

    def on_set_mode(self, link: Link, m) -> None:
        if m.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            mode = decode_custom_mode(m.custom_mode)
            if mode is None:  # counted, not logged: a flood of these must not fill the log
                raise Rejected(f"SET_MODE: unknown PX4 custom mode 0x{m.custom_mode:08x}")
            self.v.commander.set_mode(mode.main, mode.sub, self.v.state, self.v.now)

    # -- commands --
    def on_command_long(self, link: Link, m) -> None:
        params = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        self._command(link, m, m.command, params)

    def on_command_int(self, link: Link, m) -> None:
        lat = m.x / 1e7 if m.x != 0x7FFFFFFF else NAN
        lon = m.y / 1e7 if m.y != 0x7FFFFFFF else NAN
        z = m.z
        if m.frame in _RELATIVE_ALT_FRAMES and math.isfinite(z):
            z += self.origin.alt_m - self.v.commander.home[2]  # above home -> AMSL
        elif m.frame not in _AMSL_FRAMES and m.command in _POSITION_COMMANDS:
            raise Rejected(f"COMMAND_INT frame {m.frame} not supported for {m.command}")
        params = (m.param1, m.param2, m.param3, m.param4, lat, lon, z)
        self._command(link, m, m.command, params)

    def _command(self, link: Link, m, command: int, p: tuple) -> None:
        # Every command addressed here is acknowledged, whatever its parameters: NaN or
        # infinite values that cannot be converted are DENIED (as PX4 denies bad params).
        try:
            result, after = self._run_command(link, command, p)
        except (Rejected, ValueError, OverflowError):
            result, after = cmdr.DENIED, None
            link.stats["rejected"] += 1
        except Exception as e:
            result, after = cmdr.FAILED, None
            link.drop("handler_error", f"command {command}: {type(e).__name__}: {e}")
            log.debug("error running command %d", command, exc_info=True)
        link.send(
            M.MAVLink_command_ack_message(
                command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()
            )
        )
        if after is not None:
            after()

    def _run_command(self, link: Link, command: int, p: tuple):
        v, c = self.v, self.v.commander
        s, now = v.state, v.now
        if command == M.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] == 1.0:
                return c.arm(s, now), None
            if p[0] == 0.0:
                return c.disarm(p[1] == cmdr.FORCE_DISARM_MAGIC, now), None
            return cmdr.DENIED, None
        if command == M.MAV_CMD_NAV_TAKEOFF:
            return c.takeoff(s, now, p[6], self.origin.alt_m), None
        if command == M.MAV_CMD_NAV_LAND:
            return c.land(s, now), None
        if command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return c.return_to_launch(s, now), None
        if command == M.MAV_CMD_DO_SET_MODE:
            if not (math.isfinite(p[0]) and math.isfinite(p[1])):
                return cmdr.DENIED, None
            if not int(p[0]) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return c.set_base_mode(int(p[0]), s, now), None
            sub = int(p[2]) if math.isfinite(p[2]) else 0  # PX4 casts an unset (NaN) sub to 0
            return c.set_mode(int(p[1]), sub, s, now), None
        if command == M.MAV_CMD_DO_REPOSITION:
            return c.reposition(s, now, self._reposition_target(p), p[3]), None  # yaw rad, as PX4
        if command == M.MAV_CMD_DO_SET_MISSION_CURRENT:
            seq = int(p[0]) if math.isfinite(p[0]) else -1
            return (cmdr.ACCEPTED if self.missions.on_set_current(seq) else cmdr.DENIED), None
        if command == M.MAV_CMD_DO_ORBIT:
            return c.do_orbit(s, now, p, *self._orbit_center(p)), None
        if command == M.MAV_CMD_INJECT_FAILURE:
            result = c.inject_failure(p[0], p[1], p[2], now)
            if not c.failures.link_down:
                self._mute(False)  # before the ack: the link is back
                return result, None
            return result, lambda: self._mute(True)  # after the ack: the link goes silent
        if command == M.MAV_CMD_DO_FLIGHTTERMINATION:
            return (c.terminate() if p[0] > 0.5 else cmdr.ACCEPTED), None
        if command == M.MAV_CMD_DO_CHANGE_SPEED:
            if math.isfinite(p[1]) and p[1] > 0:
                v.set_param("MPC_XY_CRUISE", min(max(p[1], 3.0), 20.0))
            return cmdr.ACCEPTED, None
        if command == M.MAV_CMD_REQUEST_MESSAGE:
            return self._request_message(link, int(p[0]) if math.isfinite(p[0]) else -1)
        if command == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            return self._request_message(link, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        if command == M.MAV_CMD_REQUEST_PROTOCOL_VERSION:
            return self._request_message(link, MAVLINK_MSG_ID_PROTOCOL_VERSION)
        if command == M.MAV_CMD_GET_HOME_POSITION:
            return self._request_message(link, M.MAVLINK_MSG_ID_HOME_POSITION)
        if command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._set_interval(link, p), None
        if command == M.MAV_CMD_GET_MESSAGE_INTERVAL:
            if not (math.isfinite(p[0]) and 0 <= p[0] <= 0xFFFF):
                return cmdr.DENIED, None
            mid = int(p[0])
            iv = 1e6 if mid == M.MAVLINK_MSG_ID_HEARTBEAT else link.streams.interval_us(mid)
            return cmdr.ACCEPTED, lambda: link.send(
                M.MAVLink_message_interval_message(mid, int(round(iv)))
            )
        return cmdr.UNSUPPORTED, None

    def _request_message(self, link: Link, msg_id: int):
        if not self.tm.can_build(msg_id):
            return cmdr.DENIED, None
        return cmdr.ACCEPTED, lambda: link.send(self.tm.build(msg_id))

    def _set_interval(self, link: Link, p: tuple) -> int:
        if not (math.isfinite(p[0]) and math.isfinite(p[1])):
            return cmdr.DENIED
        msg_id = int(p[0])
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
            return cmdr.FAILED  # PX4's heartbeat rate is fixed
        if not self.tm.can_build(msg_id) or msg_id in _ON_REQUEST_ONLY:
            return cmdr.DENIED
        return cmdr.ACCEPTED if link.streams.set_interval_us(msg_id, p[1]) else cmdr.DENIED

    def _mute(self, muted: bool) -> None:
        for link in self.links:
            link.muted = muted

    def _orbit_center(self, p: tuple) -> tuple[tuple[float, float] | None, float]:
        """DO_ORBIT centre (local x, y; None: the vehicle decides) and z (NaN: same)."""
        center = None
        if math.isfinite(p[4]) and math.isfinite(p[5]):
            if not (-90 <= p[4] <= 90 and -180 <= p[5] <= 180):
                raise Rejected("orbit centre latitude/longitude out of range")
            center = self._latlon_to_local(p[4], p[5])
        z = self.origin.alt_m - p[6] if math.isfinite(p[6]) else NAN
        return center, z

    def _reposition_target(self, p: tuple) -> tuple[float, float, float]:
        s = self.v.state
        x, y, z = s.position
        if math.isfinite(p[4]) and math.isfinite(p[5]):
            if not (-90 <= p[4] <= 90 and -180 <= p[5] <= 180):
                raise Rejected("reposition latitude/longitude out of range")
            north, east = self.origin.project(p[4], p[5])
            x, y = north - self.home_en[1], east - self.home_en[0]
        if math.isfinite(p[6]):
            z = self.origin.alt_m - p[6]
        if max(abs(x), abs(y), abs(z)) > _MAX_POS_M:
            raise Rejected("reposition target too far")
        return (x, y, z)


def _param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0].strip()


def _checked(value: float, limit: float, what: str) -> float:
    if not math.isfinite(value) or abs(value) > limit:
        raise Rejected(f"{what} {value} not finite or beyond {limit}")
    return float(value)


def _vector(mask: int, bits: tuple[int, int, int], values, limit: float, what: str):
    ignored = [bool(mask & b) for b in bits]
    if ignored[0] != ignored[1]:
        raise Rejected(f"{what}: x and y must come together")
    return tuple(
        NAN if ig else _checked(v, limit, what) for ig, v in zip(ignored, values, strict=True)
    )


def _rotate_yaw(v: tuple, psi: float) -> tuple:
    if math.isnan(v[0]):
        return v
    c, s = math.cos(psi), math.sin(psi)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


__all__ = ["Link", "MessageHandler", "Rejected"]
