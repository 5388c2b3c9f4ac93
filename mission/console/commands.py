"""The operator's command line, parsed into actions (pure: text in, an action or a ParseError out).

Grammar (``ID`` a vehicle's MAVLink system id; no ids: the selected vehicle; ``all``: every
vehicle)::

    arm|disarm|hold|land|rtl [all|ID...]
    takeoff [ALT] [all|ID...]         ALT in metres above home (a first number is ALT)
    kill ID                           (the console asks for confirmation)
    start | hunt | quit | help
    strategy NAME | control position|attitude
    target X,Y,Z                      (or X Y Z) moves a static simulated target, ENU metres
    detail [ID] | param NAME [VALUE] [ID]

A typo is a :class:`ParseError` whose message is one line naming the command and what it
expected; it never escapes as anything else.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from gcs.hunt.controller import ControlMode

Targets = Literal["selected", "all"] | tuple[int, ...]

VEHICLE_VERBS = ("arm", "disarm", "hold", "land", "rtl")
COMMAND_NAMES = (
    "arm", "disarm", "takeoff", "start", "hunt", "hold", "land", "rtl", "kill",
    "strategy", "control", "target", "detail", "param", "help", "quit",
)
USAGE = {
    "arm": "arm [all|ID...]",
    "disarm": "disarm [all|ID...]",
    "takeoff": "takeoff [ALT] [all|ID...]",
    "start": "start",
    "hunt": "hunt",
    "hold": "hold [all|ID...]",
    "land": "land [all|ID...]",
    "rtl": "rtl [all|ID...]",
    "kill": "kill ID",
    "strategy": "strategy NAME",
    "control": "control position|attitude",
    "target": "target X,Y,Z",
    "detail": "detail [ID]",
    "param": "param NAME [VALUE] [ID]",
    "help": "help",
    "quit": "quit",
}
HELP = {
    "arm": "arm vehicles",
    "disarm": "disarm landed vehicles",
    "takeoff": "take off to ALT m (default the vehicle's MIS_TAKEOFF_ALT)",
    "start": "take off, fly to the start points and hunt, as `uav-hunt run` does",
    "hunt": "hunt from where the airborne vehicles are",
    "hold": "stop the setpoints and hold position",
    "land": "land",
    "rtl": "return to launch",
    "kill": "stop the motors now (asks first)",
    "strategy": "the strategy of the next hunt",
    "control": "position or attitude setpoints for the next hunt",
    "target": "move the static target of the simulated world",
    "detail": "the detail view of a vehicle",
    "param": "read a PX4 parameter (or set it and read it back)",
    "help": "list the commands",
    "quit": "quit (asks first if vehicles are in the air)",
}


class ParseError(ValueError):
    """A command line that is not a command: one line for the operator."""


@dataclass(frozen=True)
class VehicleAction:
    """arm/disarm/takeoff/hold/land/rtl/kill on some vehicles."""

    command: str
    targets: Targets
    altitude: float | None = None  # takeoff only


MissionCommand = Literal["start", "hunt", "quit", "help"]
MISSION_COMMANDS: dict[str, MissionCommand] = {
    "start": "start", "hunt": "hunt", "quit": "quit", "help": "help"
}
CONTROL_MODES: dict[str, ControlMode] = {"position": "position", "attitude": "attitude"}


@dataclass(frozen=True)
class MissionAction:
    """start / hunt / quit / help: no arguments."""

    command: MissionCommand


@dataclass(frozen=True)
class StrategyAction:
    name: str


@dataclass(frozen=True)
class ControlAction:
    mode: ControlMode


@dataclass(frozen=True)
class TargetAction:
    position: tuple[float, float, float]


@dataclass(frozen=True)
class DetailAction:
    sysid: int | None  # None: the selected vehicle


@dataclass(frozen=True)
class ParamAction:
    name: str
    value: float | None
    sysid: int | None  # None: the selected vehicle


Action = (
    VehicleAction | MissionAction | StrategyAction | ControlAction | TargetAction
    | DetailAction | ParamAction
)


def _number(text: str) -> float | None:
    try:
        x = float(text)
    except ValueError:
        return None
    return x if math.isfinite(x) else None


def _sysid(cmd: str, text: str, sysids: Sequence[int]) -> int:
    known = ", ".join(map(str, sysids))
    try:
        s = int(text)
    except ValueError:
        raise ParseError(f"{cmd}: expected a vehicle id ({known}), got {text!r}") from None
    if s not in sysids:
        raise ParseError(f"{cmd}: no vehicle {s} (vehicles: {known})")
    return s


def _targets(cmd: str, args: Sequence[str], sysids: Sequence[int]) -> Targets:
    if not args:
        return "selected"
    if [a.lower() for a in args] == ["all"]:
        return "all"
    if any(a.lower() == "all" for a in args):
        raise ParseError(f"{cmd}: `all` goes alone (usage: {USAGE[cmd]})")
    ids = tuple(dict.fromkeys(_sysid(cmd, a, sysids) for a in args))
    return ids


def parse(line: str, sysids: Sequence[int], strategies: Sequence[str] = ()) -> Action:
    """The action a command line asks for; ParseError (one line) if it is not one."""
    words = line.replace(",", " ").split() if line.strip().lower().startswith("target") else (
        line.split()
    )
    if not words:
        raise ParseError("empty command (try `help`)")
    cmd, args = words[0].lower(), words[1:]
    if cmd not in COMMAND_NAMES:
        close = difflib.get_close_matches(cmd, COMMAND_NAMES, n=2, cutoff=0.6)
        hint = f"; did you mean {' or '.join(close)}?" if close else ""
        raise ParseError(f"unknown command {words[0]!r}{hint} (`help` lists them)")

    def expect_none() -> None:
        if args:
            raise ParseError(f"{cmd}: takes no arguments, got {' '.join(args)!r}")

    if cmd in VEHICLE_VERBS:
        return VehicleAction(cmd, _targets(cmd, args, sysids))
    if cmd == "takeoff":
        altitude = None
        if args and args[0].lower() != "all":
            # The first argument, if a number, is always the altitude: `takeoff 3` is 3 m.
            altitude = _number(args[0])
            if altitude is None:
                raise ParseError(f"takeoff: expected an altitude in metres first, got "
                                 f"{args[0]!r} (usage: {USAGE['takeoff']})")
            args = args[1:]
        if altitude is not None and not 0.5 <= altitude <= 100.0:
            raise ParseError(f"takeoff: altitude must be 0.5..100 m, got {altitude:g}")
        return VehicleAction("takeoff", _targets(cmd, args, sysids), altitude)
    if cmd == "kill":
        if len(args) != 1:
            raise ParseError("kill: expected exactly one vehicle id (usage: kill ID)")
        return VehicleAction("kill", (_sysid(cmd, args[0], sysids),))
    if cmd in MISSION_COMMANDS:
        expect_none()
        return MissionAction(MISSION_COMMANDS[cmd])
    if cmd == "strategy":
        if len(args) != 1:
            names = ", ".join(strategies) or "a strategy name"
            raise ParseError(f"strategy: expected one name ({names})")
        if strategies and args[0] not in strategies:
            raise ParseError(
                f"strategy: unknown {args[0]!r} (available: {', '.join(strategies)})"
            )
        return StrategyAction(args[0])
    if cmd == "control":
        mode = CONTROL_MODES.get(args[0].lower()) if len(args) == 1 else None
        if mode is None:
            got = " ".join(args) or "nothing"
            raise ParseError(f"control: expected position or attitude, got {got!r}")
        return ControlAction(mode)
    if cmd == "target":
        xs = [x for x in (_number(a) for a in args) if x is not None]
        if len(args) != 3 or len(xs) != 3:
            got = " ".join(args) or "nothing"
            raise ParseError(f"target: expected three numbers X,Y,Z in metres, got {got!r}")
        return TargetAction((xs[0], xs[1], xs[2]))
    if cmd == "detail":
        if len(args) > 1:
            raise ParseError("detail: expected at most one vehicle id (usage: detail [ID])")
        return DetailAction(_sysid(cmd, args[0], sysids) if args else None)
    # param NAME [VALUE] [ID]
    if not args or len(args) > 3:
        raise ParseError("param: expected a name, then optionally VALUE and ID "
                         "(usage: param NAME [VALUE] [ID])")
    name = args[0].upper()
    if not name.replace("_", "").isalnum() or len(name) > 16:
        raise ParseError(f"param: {args[0]!r} is not a PX4 parameter name (A-Z, 0-9, _; <= 16)")
    value = None
    sysid = None
    if len(args) >= 2:
        value = _number(args[1])
        if value is None:
            raise ParseError(f"param: value must be a number, got {args[1]!r}")
    if len(args) == 3:
        sysid = _sysid(cmd, args[2], sysids)
    return ParamAction(name, value, sysid)


def resolve(targets: Targets, selected: int | None, sysids: Sequence[int]) -> tuple[int, ...]:
    """The vehicles an action's targets name, given the table's selected vehicle."""
    if targets == "all":
        return tuple(sysids)
    if targets == "selected":
        return () if selected is None else (selected,)
    return tuple(targets)


def help_lines() -> list[str]:
    return [f"{USAGE[c]:<28} {HELP[c]}" for c in COMMAND_NAMES]
