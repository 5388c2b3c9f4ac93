"""The operator command line: every command parses to its action; typos give one line."""

import pytest

from mission.console.commands import (
    ControlAction,
    DetailAction,
    MissionAction,
    ParamAction,
    ParseError,
    StrategyAction,
    TargetAction,
    VehicleAction,
    help_lines,
    parse,
    resolve,
)

IDS = (1, 2, 3, 4)
STRATS = ("pso", "flocking", "sliding_mode")


@pytest.mark.parametrize(
    ("line", "action"),
    [
        ("arm", VehicleAction("arm", "selected")),
        ("arm all", VehicleAction("arm", "all")),
        ("ARM 2 3", VehicleAction("arm", (2, 3))),
        ("disarm 1 1", VehicleAction("disarm", (1,))),
        ("hold all", VehicleAction("hold", "all")),
        ("land 4", VehicleAction("land", (4,))),
        ("rtl", VehicleAction("rtl", "selected")),
        ("takeoff", VehicleAction("takeoff", "selected", None)),
        ("takeoff 3", VehicleAction("takeoff", "selected", 3.0)),
        ("takeoff 2.5 all", VehicleAction("takeoff", "all", 2.5)),
        ("takeoff all", VehicleAction("takeoff", "all", None)),
        ("takeoff 4 1 2", VehicleAction("takeoff", (1, 2), 4.0)),
        ("kill 3", VehicleAction("kill", (3,))),
        ("start", MissionAction("start")),
        ("hunt", MissionAction("hunt")),
        ("quit", MissionAction("quit")),
        ("strategy flocking", StrategyAction("flocking")),
        ("control attitude", ControlAction("attitude")),
        ("target 1,2,3", TargetAction((1.0, 2.0, 3.0))),
        ("target 1, -2.5 ,8", TargetAction((1.0, -2.5, 8.0))),
        ("target 0 0 8", TargetAction((0.0, 0.0, 8.0))),
        ("detail", DetailAction(None)),
        ("detail 2", DetailAction(2)),
        ("param mpc_xy_vel_max", ParamAction("MPC_XY_VEL_MAX", None, None)),
        ("param MIS_TAKEOFF_ALT 3.5 2", ParamAction("MIS_TAKEOFF_ALT", 3.5, 2)),
    ],
)
def test_commands_parse(line, action):
    assert parse(line, IDS, STRATS) == action


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("", "empty command (try `help`)"),
        ("lnad all", "unknown command 'lnad'; did you mean land? (`help` lists them)"),
        ("xyz", "unknown command 'xyz' (`help` lists them)"),
        ("arm 7", "arm: no vehicle 7 (vehicles: 1, 2, 3, 4)"),
        ("arm x", "arm: expected a vehicle id (1, 2, 3, 4), got 'x'"),
        ("land all 2", "land: `all` goes alone (usage: land [all|ID...])"),
        ("kill", "kill: expected exactly one vehicle id (usage: kill ID)"),
        ("kill all", "kill: expected a vehicle id (1, 2, 3, 4), got 'all'"),
        ("takeoff high", "takeoff: expected an altitude in metres first, got 'high' "
                         "(usage: takeoff [ALT] [all|ID...])"),
        ("takeoff 500", "takeoff: altitude must be 0.5..100 m, got 500"),
        ("start now", "start: takes no arguments, got 'now'"),
        ("strategy", "strategy: expected one name (pso, flocking, sliding_mode)"),
        ("strategy greedy", "strategy: unknown 'greedy' (available: pso, flocking, "
                            "sliding_mode)"),
        ("control fast", "control: expected position or attitude, got 'fast'"),
        ("target 1,2", "target: expected three numbers X,Y,Z in metres, got '1 2'"),
        ("target a,b,c", "target: expected three numbers X,Y,Z in metres, got 'a b c'"),
        ("param", "param: expected a name, then optionally VALUE and ID "
                  "(usage: param NAME [VALUE] [ID])"),
        ("param X one", "param: value must be a number, got 'one'"),
        ("detail 1 2", "detail: expected at most one vehicle id (usage: detail [ID])"),
    ],
)
def test_typos_give_one_line_naming_the_command(line, message):
    with pytest.raises(ParseError) as e:
        parse(line, IDS, STRATS)
    assert str(e.value) == message
    assert "\n" not in str(e.value)


def test_resolve_targets():
    assert resolve("selected", 3, IDS) == (3,)
    assert resolve("selected", None, IDS) == ()
    assert resolve("all", 3, IDS) == IDS
    assert resolve((2, 4), 1, IDS) == (2, 4)


def test_help_lists_every_command():
    lines = help_lines()
    assert len(lines) == 16
    assert lines[0].startswith("arm [all|ID...]")
