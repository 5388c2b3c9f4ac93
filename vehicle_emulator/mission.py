"""Missions as PX4 handles them: the vehicle side of the mission protocol and AUTO.MISSION.

``MissionProtocol`` answers uploads (MISSION_COUNT -> MISSION_REQUEST_INT ... ->
MISSION_ACK), downloads and clears, as PX4's MavlinkMissionManager does, for all three
mission types: the mission, the geofence (inclusion/exclusion polygons and circles,
enforced by :mod:`vehicle_emulator.geofence`) and rally points (stored and given back;
the emulator's Return flies home, as PX4 with RTL_TYPE 0). ``MissionRunner`` flies the
stored plan in local NED for the commander: NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND,
NAV_RETURN_TO_LAUNCH, NAV_LOITER_TIME / NAV_LOITER_UNLIM and DO_CHANGE_SPEED; it reports
each finished item (MISSION_ITEM_REACHED) and the current one (MISSION_CURRENT).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from protocol.mavlink import mavlink

from .control import TrajectorySetpoint
from .geofence import Circle, Geofence, Polygon
from .params import ParamStore
from .rotation import Vec3

log = logging.getLogger(__name__)
M = mavlink
NAN = math.nan

MAX_ITEMS = 500  # PX4's dataman keeps up to DM_KEY_WAYPOINTS_OFFBOARD_MAX items
SUPPORTED = (
    M.MAV_CMD_NAV_WAYPOINT,
    M.MAV_CMD_NAV_LOITER_UNLIM,
    M.MAV_CMD_NAV_LOITER_TIME,
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    M.MAV_CMD_NAV_LAND,
    M.MAV_CMD_NAV_TAKEOFF,
    M.MAV_CMD_DO_CHANGE_SPEED,
)
_RELATIVE = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
_AMSL = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT)
_NO_POSITION = (M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_CMD_DO_CHANGE_SPEED)
_POLYGON = (
    M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
)
_CIRCLE = (M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION)
_INCLUSION = (M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION)
_COMMANDS_OF_TYPE = {
    M.MAV_MISSION_TYPE_MISSION: SUPPORTED,
    M.MAV_MISSION_TYPE_FENCE: _POLYGON + _CIRCLE,
    M.MAV_MISSION_TYPE_RALLY: (M.MAV_CMD_NAV_RALLY_POINT,),
}


@dataclass(frozen=True)
class RawItem:
    """One item exactly as uploaded (x, y in degrees * 1e7), kept for download."""

    seq: int
    frame: int
    command: int
    autocontinue: int
    params: tuple[float, float, float, float]
    x: int
    y: int
    z: float


@dataclass(frozen=True)
class NavItem:
    """An item in the vehicle's local NED frame. NaN x/y: where the vehicle is; relative:
    z is an altitude above home, else a local z."""

    seq: int
    command: int
    x: float
    y: float
    z: float
    relative: bool
    params: tuple[float, float, float, float]


class MissionError(ValueError):
    """A mission item the vehicle cannot take; carries the MAV_MISSION_RESULT to answer."""
    def __init__(self, result: int, why: str) -> None:
        super().__init__(why)
        self.result = result


@dataclass
class MissionProtocol:
    """Vehicle side of the mission microservice for one vehicle (all links share it)."""

    to_local: Callable[[float, float], tuple[float, float]]  # lat, lon deg -> local x, y
    origin_alt: float
    runner: MissionRunner
    say: Callable[[int, str], None] = lambda severity, text: None
    items: list[RawItem] = field(default_factory=list)
    fence: Geofence = field(default_factory=Geofence)
    fence_items: list[RawItem] = field(default_factory=list)
    rally_items: list[RawItem] = field(default_factory=list)
    _incoming: list[RawItem] | None = None
    _incoming_type: int = 0
    _expected: int = 0
    _count: int = 0
    _partner: tuple[int, int] = (0, 0)

    def _stored(self, mission_type: int) -> list[RawItem]:
        if mission_type == M.MAV_MISSION_TYPE_FENCE:
            return self.fence_items
        if mission_type == M.MAV_MISSION_TYPE_RALLY:
            return self.rally_items
        return self.items

    # -- upload --
    def on_count(self, partner: tuple[int, int], count: int, mission_type: int) -> list:
        if mission_type not in _COMMANDS_OF_TYPE:
            return [self._ack(partner, M.MAV_MISSION_UNSUPPORTED, mission_type)]
        if count > MAX_ITEMS:
            return [self._ack(partner, M.MAV_MISSION_NO_SPACE, mission_type)]
        if count == 0:
            self._store([], mission_type)
            return [self._ack(partner, M.MAV_MISSION_ACCEPTED, mission_type)]
        self._incoming, self._expected, self._count, self._partner = [], 0, count, partner
        self._incoming_type = mission_type
        return [M.MAVLink_mission_request_int_message(*partner, 0, mission_type)]

    def on_item(self, partner: tuple[int, int], m, is_int: bool) -> list:
        if self._incoming is None or partner != self._partner:
            return []
        mission_type = getattr(m, "mission_type", 0)
        if mission_type != self._incoming_type:
            return []
        if m.seq != self._expected:  # a duplicate or a stray: ask again for the one we want
            return [M.MAVLink_mission_request_int_message(*partner, self._expected, mission_type)]
        x, y = (m.x, m.y) if is_int else (int(round(m.x * 1e7)), int(round(m.y * 1e7)))
        item = RawItem(
            m.seq, m.frame, m.command, m.autocontinue, (m.param1, m.param2, m.param3, m.param4),
            x, y, m.z,
        )  # fmt: skip
        try:
            self._check(item, mission_type)
        except MissionError as e:
            log.warning("mission item %d refused: %s", m.seq, e)
            self.say(M.MAV_SEVERITY_WARNING, f"Mission item {m.seq} refused: {e}")
            self._incoming = None
            return [self._ack(partner, e.result, mission_type)]
        self._incoming.append(item)
        self._expected += 1
        if self._expected < self._count:
            return [M.MAVLink_mission_request_int_message(*partner, self._expected, mission_type)]
        items, self._incoming = self._incoming, None
        if mission_type == M.MAV_MISSION_TYPE_FENCE:
            try:
                zones = self._fence_zones(items)
            except MissionError as e:
                log.warning("geofence refused: %s", e)
                self.say(M.MAV_SEVERITY_WARNING, f"Geofence refused: {e}")
                return [self._ack(partner, e.result, mission_type)]
            self.fence.load(zones)
        self._store(items, mission_type)
        return [self._ack(partner, M.MAV_MISSION_ACCEPTED, mission_type)]

    # -- download and clear --
    def on_request_list(self, partner: tuple[int, int], mission_type: int) -> list:
        n = len(self._stored(mission_type)) if mission_type in _COMMANDS_OF_TYPE else 0
        return [M.MAVLink_mission_count_message(*partner, n, mission_type)]

    def on_request(self, partner: tuple[int, int], seq: int, mission_type: int, is_int: bool):
        stored = self._stored(mission_type)
        if mission_type not in _COMMANDS_OF_TYPE or not 0 <= seq < len(stored):
            return [self._ack(partner, M.MAV_MISSION_INVALID_SEQUENCE, mission_type)]
        it = stored[seq]
        mission = mission_type == M.MAV_MISSION_TYPE_MISSION
        current = int(mission and seq == self.runner.current)
        if is_int:
            return [
                M.MAVLink_mission_item_int_message(
                    *partner, seq, it.frame, it.command, current, it.autocontinue,
                    *it.params, it.x, it.y, it.z, mission_type,
                )
            ]  # fmt: skip
        return [
            M.MAVLink_mission_item_message(
                *partner, seq, it.frame, it.command, current, it.autocontinue,
                *it.params, it.x / 1e7, it.y / 1e7, it.z, mission_type,
            )
        ]  # fmt: skip

    def on_clear(self, partner: tuple[int, int], mission_type: int) -> list:
        if mission_type == M.MAV_MISSION_TYPE_ALL:
            for mt in _COMMANDS_OF_TYPE:
                self._store([], mt)
        elif mission_type in _COMMANDS_OF_TYPE:
            self._store([], mission_type)
        return [self._ack(partner, M.MAV_MISSION_ACCEPTED, mission_type)]

    def on_set_current(self, seq: int) -> bool:
        if not 0 <= seq < len(self.items):
            return False
        self.runner.set_current(seq)
        return True

    # -- helpers --
    def _ack(self, partner: tuple[int, int], result: int, mission_type: int):
        return M.MAVLink_mission_ack_message(*partner, result, mission_type)

    def _check(self, it: RawItem, mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> None:
        if it.command not in _COMMANDS_OF_TYPE[mission_type]:
            raise MissionError(M.MAV_MISSION_UNSUPPORTED, f"command {it.command} not supported")
        if it.command in _NO_POSITION:
            return
        if it.frame not in _RELATIVE + _AMSL:
            raise MissionError(M.MAV_MISSION_UNSUPPORTED_FRAME, f"frame {it.frame}")
        lat, lon = it.x / 1e7, it.y / 1e7
        here = it.x == 0 and it.y == 0  # PX4: 0/0 on takeoff/land means "where the vehicle is"
        if not here and not -90.0 <= lat <= 90.0:
            raise MissionError(M.MAV_MISSION_INVALID_PARAM5_X, f"latitude {lat}")
        if not here and not -180.0 <= lon <= 180.0:
            raise MissionError(M.MAV_MISSION_INVALID_PARAM6_Y, f"longitude {lon}")
        if not math.isfinite(it.z) and it.command != M.MAV_CMD_NAV_LAND:
            raise MissionError(M.MAV_MISSION_INVALID_PARAM7, f"altitude {it.z}")

    def _fence_zones(self, items: list[RawItem]) -> list[Polygon | Circle]:
        """Fence items -> zones in local NED; a polygon is its vertices in a row, each
        carrying the vertex count in param1 (PX4 refuses a fence that breaks this)."""
        zones: list[Polygon | Circle] = []
        i = 0
        while i < len(items):
            it = items[i]
            inclusion = it.command in _INCLUSION
            if it.command in _CIRCLE:
                r = it.params[0]
                if not (math.isfinite(r) and r > 0):
                    raise MissionError(M.MAV_MISSION_INVALID_PARAM1, f"circle radius {r}")
                zones.append(Circle(self.to_local(it.x / 1e7, it.y / 1e7), r, inclusion))
                i += 1
                continue
            n = int(it.params[0]) if math.isfinite(it.params[0]) else 0
            group = items[i : i + n]
            if (
                n < 3
                or len(group) < n
                or any(g.command != it.command or int(g.params[0]) != n for g in group)
            ):
                raise MissionError(M.MAV_MISSION_INVALID_PARAM1, f"polygon at item {i}")
            zones.append(
                Polygon(tuple(self.to_local(g.x / 1e7, g.y / 1e7) for g in group), inclusion)
            )
            i += n
        return zones

    def _store(self, items: list[RawItem], mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> None:
        if mission_type == M.MAV_MISSION_TYPE_FENCE:
            self.fence_items = items
            if not items:
                self.fence.load([])
            log.info("geofence of %d items stored", len(items))
            return
        if mission_type == M.MAV_MISSION_TYPE_RALLY:
            self.rally_items = items
            log.info("%d rally points stored", len(items))
            return
        self.items = items
        plan = []
        for it in items:
            x = y = NAN
            here = it.x == 0 and it.y == 0 and it.command != M.MAV_CMD_NAV_WAYPOINT
            if it.command not in _NO_POSITION and not here:
                x, y = self.to_local(it.x / 1e7, it.y / 1e7)
            relative = it.frame in _RELATIVE
            z = it.z if relative or not math.isfinite(it.z) else self.origin_alt - it.z
            plan.append(NavItem(it.seq, it.command, x, y, z, relative, it.params))
        self.runner.load(plan)
        log.info("mission of %d items stored: %s", len(items), [it.command for it in items])


@dataclass
class MissionRunner:
    """AUTO.MISSION: which item is current, and what the controllers should fly for it."""

    plan: list[NavItem] = field(default_factory=list)
    current: int = 0
    events: list[tuple[str, int]] = field(default_factory=list)  # ("reached" | "current", seq)
    finished: bool = False
    speed: float = NAN  # DO_CHANGE_SPEED; NaN: MPC_XY_CRUISE
    _climb_first: bool = False
    _anchor: Vec3 = (0.0, 0.0, 0.0)
    _hold_until: float | None = None
    _yaw: float = 0.0
    _track: tuple = ()
    _run_s: float = 0.0
    _run_v: float = 0.0
    _run_t: float = 0.0

    def load(self, plan: list[NavItem]) -> None:
        self.plan = plan
        self.finished = False
        self.speed = NAN
        self.set_current(0)

    @property
    def valid(self) -> bool:
        return any(it.command != M.MAV_CMD_DO_CHANGE_SPEED for it in self.plan)

    def set_current(self, seq: int) -> None:
        self.current = seq
        self._hold_until = None
        self.events.append(("current", seq))

    def start(self, position: Vec3, yaw: float, landed: bool) -> None:
        """Entering AUTO.MISSION: resume at the current item (from the start once finished)."""
        if self.finished or self.current >= len(self.plan):
            self.finished = False
            self.set_current(0)
        self._climb_first = landed
        self._anchor = position
        self._yaw = yaw
        self._hold_until = None

    def take_events(self) -> list[tuple[str, int]]:
        out, self.events = self.events, []
        return out

    def _advance(self, position: Vec3) -> None:
        self.events.append(("reached", self.plan[self.current].seq))
        self._anchor = position
        self._hold_until = None
        if self.current + 1 < len(self.plan):
            self.set_current(self.current + 1)
        else:
            self.finished = True
            self.current = len(self.plan)

    def landed(self, position: Vec3) -> None:
        """The commander saw the touchdown of a NAV_LAND item."""
        if not self.finished and self.current < len(self.plan):
            self._advance(position)
        self.finished = True

    def step(
        self, position: Vec3, velocity: Vec3, now: float, home: Vec3, p: ParamStore
    ) -> tuple[str, TrajectorySetpoint | None]:
        """('fly', setpoint) | ('hold', None) at the end | ('rtl', None) | ('land', setpoint)."""
        while not self.finished and self.current < len(self.plan):
            it = self.plan[self.current]
            if it.command == M.MAV_CMD_DO_CHANGE_SPEED:
                if math.isfinite(it.params[1]) and it.params[1] > 0:
                    self.speed = it.params[1]
                self._advance(position)
                continue
            if it.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                # PX4 hands over to Return, and (since its MISSION_CURRENT carries
                # mission_state) counts the item reached and the mission complete.
                self._advance(position)
                return "rtl", None
            break
        if self.finished or self.current >= len(self.plan):
            return "hold", None
        it = self.plan[self.current]
        ax, ay, az = self._anchor
        x = it.x if math.isfinite(it.x) else ax
        y = it.y if math.isfinite(it.y) else ay
        if math.isfinite(it.z):
            z = home[2] - it.z if it.relative else it.z
        else:
            z = position[2]
        alt_rad = p["NAV_MC_ALT_RAD"]
        if self._climb_first:
            # PX4 takes off before a mission started on the ground: straight up at the
            # current position to the first item's altitude, MIS_TAKEOFF_ALT at least.
            z_to = min(z, home[2] - p["MIS_TAKEOFF_ALT"])
            if position[2] - z_to > alt_rad:
                return "fly", self._climb(ax, ay, z_to, position, p)
            self._climb_first = False
            self._anchor = position
        if it.command == M.MAV_CMD_NAV_TAKEOFF:
            if abs(position[2] - z) > alt_rad:
                return "fly", self._climb(ax, ay, z, position, p)
            self._advance(position)
            return self.step(position, velocity, now, home, p)
        if it.command == M.MAV_CMD_NAV_LAND:
            if math.hypot(x - position[0], y - position[1]) > p["NAV_ACC_RAD"] and math.isfinite(
                it.x
            ):
                return "fly", self._goto(x, y, position[2], position, velocity, now, p)
            return "land", TrajectorySetpoint((x, y, NAN), yaw=self._yaw)
        # NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM: get there, then wait.
        accept = it.params[1] if it.command == M.MAV_CMD_NAV_WAYPOINT else 0.0
        if not (math.isfinite(accept) and accept > 0):
            accept = p["NAV_ACC_RAD"]
        if it.command == M.MAV_CMD_NAV_LOITER_TIME:
            hold_s = it.params[0]
        elif it.command == M.MAV_CMD_NAV_WAYPOINT:
            hold_s = it.params[0]
        else:
            hold_s = math.inf
        yaw_deg = it.params[3] if it.command == M.MAV_CMD_NAV_WAYPOINT else NAN
        sp = self._goto(x, y, z, position, velocity, now, p, yaw_deg)
        near = math.hypot(x - position[0], y - position[1]) < accept
        if near and abs(position[2] - z) < alt_rad:
            if self._hold_until is None:
                wait = hold_s if math.isfinite(hold_s) and hold_s > 0 else 0.0
                self._hold_until = now + wait if not math.isinf(hold_s) else math.inf
            if now >= self._hold_until:
                self._advance(position)
                return self.step(position, velocity, now, home, p)
        return "fly", sp

    def _climb(self, x: float, y: float, z: float, position: Vec3, p: ParamStore):
        climb = min(p["MPC_TKO_SPEED"], p["MPC_Z_VEL_MAX_UP"])
        vz = max(-climb, min(climb, (z - position[2]) * p["MPC_Z_P"]))
        return TrajectorySetpoint((x, y, NAN), (NAN, NAN, vz), yaw=self._yaw)

    def _goto(self, x, y, z, position: Vec3, velocity: Vec3, now: float, p, yaw_deg=NAN):
        """Position and velocity setpoints of a point that runs from the anchor to (x, y)
        at the mission speed, accelerating and braking at MPC_ACC_HOR: the trajectory
        PX4 hands its position controller, so the vehicle keeps the speed it was given.
        Faces the way it flies (PX4's MIS_YAWMODE 0) unless the item sets a yaw."""
        speed = self.speed if math.isfinite(self.speed) else p["MPC_XY_CRUISE"]
        acc = 0.5 * p["MPC_ACC_HOR"]  # leaves the velocity loop room to follow
        key = (self.current, self._anchor, x, y)
        ax, ay = self._anchor[0], self._anchor[1]
        length = math.hypot(x - ax, y - ay)
        ux, uy = ((x - ax) / length, (y - ay) / length) if length > 1e-6 else (0.0, 0.0)
        if key != self._track:
            self._track = key
            self._run_s = 0.0
            self._run_v = max(0.0, velocity[0] * ux + velocity[1] * uy)
            self._run_t = now
        dt = max(0.0, now - self._run_t)
        self._run_t = now
        left = length - self._run_s
        v = min(speed, self._run_v + acc * dt, math.sqrt(2.0 * acc * max(left, 0.0)))
        self._run_v = v
        self._run_s = min(length, self._run_s + v * dt)
        if math.isfinite(yaw_deg):
            self._yaw = math.radians(yaw_deg)
        elif length > 1.0 and math.hypot(x - position[0], y - position[1]) > 1.0:
            self._yaw = math.atan2(uy, ux)
        px, py = ax + ux * self._run_s, ay + uy * self._run_s
        return TrajectorySetpoint((px, py, z), (ux * v, uy * v, NAN), yaw=self._yaw)


__all__ = ["MissionProtocol", "MissionRunner", "NavItem", "RawItem"]
