"""Scenarios: TOML files and their validated schema (frozen dataclasses).

A scenario file (every table but ``[vehicles]`` and ``[target]`` is optional)::

    name = "fig5"                  # default: the file's stem
    description = "..."            # default: ""
    seed = 1                       # integer >= 0, default 0
    speed_factor = 4.0             # simulation speed factor K (> 0), default 1
    time_limit_s = 60.0            # hunt time limit, simulation seconds (> 0), default 60

    [arena]
    name = "fig5"                  # zenoh arena name (one key chunk); default: name sanitised
    bounds = { lower = [-10, -10, 0], upper = [10, 10, 15] }   # default +-50 m, 0..50 m

    [vehicles]
    count = 4
    homes = [[4, 4], [4, -4], [-4, 4], [-4, -4]]   # spawn points on the ground, ENU x, y (m)
    starts = [[4, 4, 5], [4, -4, 3], [-4, 4, 3], [-4, -4, 4]]  # hunt start points (z > 0)
    params = { COM_OBL_RC_ACT = 4 }                # PX4 parameters for every vehicle, default {}

    [target]        # exactly world_emulator.world's target table (static|circle|waypoints|evasive)
    motion = "static"
    position = [0, 0, 8]

    [[obstacles]]   # world_emulator.world's obstacle tables (cylinder|sphere|box); default none
    id = "pillar"
    kind = "cylinder"
    centre = [2.5, 2.5]
    radius = 0.5
    height = 10

    [formation]
    shape = "auto"  # auto|spread|tetrahedron|octahedron|cube|icosahedron|dodecahedron
    size = 1.0      # the paper's l (m), > 0

    [strategy]
    name = "pso"    # pso | flocking | sliding_mode
    params = {}     # free-form, handed to the strategy

    [control]
    mode = "position"   # position | attitude

    [limits]
    v_max = 5.0     # m/s     (defaults: the paper's limits)
    a_max = 5.0     # m/s^2
    dt = 0.2        # s

    [capture]
    radius = 0.3    # m, > 0
    hold_s = 1.0    # s, >= 0

Vehicle ``i`` (0-based, in the order of ``homes``) is MAVLink system id ``i + 1`` and PX4
instance ``i``.

Every problem raises :class:`ScenarioError`, whose text is one line
``"<file>: <key>: <what is wrong>"``; ``<file>`` is the path as given (or the ``source``
passed to :func:`scenario_from_dict`), ``<key>`` a dotted path with ``[i]`` for list items
(``vehicles.homes[2]``), ``line N`` for a TOML syntax error, or ``cannot read`` when the file
cannot be read. Unknown keys are errors everywhere (typos). Booleans are not numbers.

Checks beyond types: counts of homes and starts match ``vehicles.count``; homes are inside the
arena's x, y range and at least ``2 * VEHICLE_RADIUS_M`` apart (so are starts); starts are
inside the bounds and above the ground (z > 0); no home (on the ground, z = 0) or start lies
inside an obstacle inflated by ``VEHICLE_RADIUS_M`` (moving obstacles: at t = 0); the target
(static position, the whole circle, every waypoint, the evasive start) is inside the bounds;
the formation shape has as many vertices as there are vehicles.
"""

from __future__ import annotations

import copy
import math
import re
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import BeforeValidator, Field, Strict, TypeAdapter, ValidationError

from gcs.hunt.controller import ControlMode
from gcs.hunt.formation import PLATONIC_SIZES, SHAPES, Formation, resolve_shape
from gcs.hunt.obstacles import from_payload, signed_distance
from mission.errors import UserError
from mission.strategies import StrategyParamsError, StrategyUnavailable, strategy_params
from protocol.constants import SPEED_FACTOR_MAX, SPEED_FACTOR_MIN, VEHICLE_RADIUS_M
from protocol.keys import InvalidName, validate_chunk
from protocol.payloads import Obstacle, Vec3
from protocol.px4 import SITL_MAX_VEHICLES
from vehicle_emulator.params import ParamError, ParamStore
from world_emulator.schema import (
    BoundsTable,
    NonNegative,
    Number,
    ObstacleTable,
    Points2,
    Points3,
    Positive,
    Table,
    TargetTable,
    describe,
    fail,
    problem,
    world_from_tables,
)
from world_emulator.world import Bounds, WorldDescription, WorldError

STRATEGIES: tuple[str, ...] = ("pso", "flocking", "sliding_mode")
CONTROL_MODES: tuple[ControlMode, ...] = ("position", "attitude")
MAX_VEHICLES = 255  # MAVLink system ids 1..255
SCENARIO_DIR = Path(__file__).resolve().parent / "shipped"

_PX4_PARAM = re.compile(r"^[A-Za-z0-9_]{1,16}$")
_FORBIDDEN_IN_CHUNK = re.compile(r"[/*$#?\s]+")


class ScenarioError(UserError):
    """A scenario that cannot be run (exit 2). ``str()`` is one line:
    ``"<file>: <key>: <problem>"``."""

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = str(source)
        self.key = key
        self.problem = problem
        super().__init__(f"{self.source}: {key}: {problem}".replace("\n", " "))


# ---------------------------------------------------------------------------------------------
# the schema


@dataclass(frozen=True)
class ArenaSpec:
    """``name``: the zenoh arena (one key chunk); ``bounds``: the arena box (m, ENU)."""

    name: str
    bounds: Bounds


@dataclass(frozen=True)
class VehiclesSpec:
    """``homes[i]``: spawn point (x, y) on the ground; ``starts[i]``: hunt start (x, y, z)."""

    count: int
    homes: tuple[tuple[float, float], ...]
    starts: tuple[Vec3, ...]
    params: Mapping[str, float] = field(default_factory=dict)

    @property
    def sysids(self) -> tuple[int, ...]:
        """MAVLink system ids, vehicle i -> i + 1."""
        return tuple(range(1, self.count + 1))


@dataclass(frozen=True)
class StrategySpec:
    """The hunting strategy: its ``name`` and its ``params`` table (read by the strategy)."""

    name: str = "pso"
    params: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ControlSpec:
    """How the GCS steers the vehicles: ``position`` or ``attitude`` setpoints."""

    mode: ControlMode = "position"


@dataclass(frozen=True)
class LimitsSpec:
    """Speed (m/s) and acceleration (m/s^2) limits of the hunters; ``dt``: planning step (s)."""

    v_max: float = 5.0
    a_max: float = 5.0
    dt: float = 0.2


@dataclass(frozen=True)
class CaptureSpec:
    """Captured when every hunter is within ``radius`` of its vertex for ``hold_s``."""

    radius: float = 0.3
    hold_s: float = 1.0


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build it with :func:`load_scenario` or :func:`scenario_from_dict`.

    ``target`` and ``obstacles`` are the raw (validated) world tables, as in the file;
    ``world`` the :class:`world_emulator.world.WorldDescription` made from them.
    """

    name: str
    description: str
    seed: int
    speed_factor: float
    time_limit_s: float
    arena: ArenaSpec
    vehicles: VehiclesSpec
    target: Mapping[str, Any]
    obstacles: tuple[Mapping[str, Any], ...]
    formation: Formation
    strategy: StrategySpec
    control: ControlSpec
    limits: LimitsSpec
    capture: CaptureSpec
    world: WorldDescription = field(repr=False, compare=False)
    source: str = field(default="<scenario>", compare=False)

    @property
    def sysids(self) -> tuple[int, ...]:
        return self.vehicles.sysids

    @property
    def target_moves(self) -> bool:
        """False for a static target (the only motion with no tracking phase)."""
        return self.target.get("motion", "static") != "static"

    def world_description(self) -> WorldDescription:
        return self.world

    def with_overrides(
        self,
        *,
        strategy: str | None = None,
        control: str | None = None,
        speed_factor: float | None = None,
        seed: int | None = None,
    ) -> Scenario:
        """A copy with the given settings replaced (validated like the file; ScenarioError's
        source is ``"override"``). A different strategy name starts with empty params (they
        belong to the strategy they were written for)."""
        changes: dict[str, Any] = {}
        if strategy is not None:
            name = _override("strategy.name", strategy)
            params = self.strategy.params if name == self.strategy.name else {}
            changes["strategy"] = StrategySpec(name, params)
        if control is not None:
            changes["control"] = ControlSpec(_override("control.mode", control))
        if speed_factor is not None:
            changes["speed_factor"] = float(_override("speed_factor", speed_factor))
        if seed is not None:
            changes["seed"] = _override("seed", seed)
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a TOML-shaped dict; ``scenario_from_dict`` reads it back equal."""
        b = self.arena.bounds
        return {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "speed_factor": self.speed_factor,
            "time_limit_s": self.time_limit_s,
            "arena": {
                "name": self.arena.name,
                "bounds": {"lower": list(b.lower), "upper": list(b.upper)},
            },
            "vehicles": {
                "count": self.vehicles.count,
                "homes": [list(h) for h in self.vehicles.homes],
                "starts": [list(s) for s in self.vehicles.starts],
                "params": dict(self.vehicles.params),
            },
            "target": copy.deepcopy(dict(self.target)),
            "obstacles": [copy.deepcopy(dict(o)) for o in self.obstacles],
            "formation": {"shape": self.formation.shape, "size": self.formation.size},
            "strategy": {
                "name": self.strategy.name,
                "params": copy.deepcopy(dict(self.strategy.params)),
            },
            "control": {"mode": self.control.mode},
            "limits": {
                "v_max": self.limits.v_max,
                "a_max": self.limits.a_max,
                "dt": self.limits.dt,
            },
            "capture": {"radius": self.capture.radius, "hold_s": self.capture.hold_s},
        }


# ---------------------------------------------------------------------------------------------
# the file's tables (pydantic; the world's tables are world_emulator.schema's)


def _fmt_point(p: Any) -> str:
    return "[" + ", ".join(f"{v:g}" for v in p) + "]"


def _choice(options: tuple[str, ...], what: str) -> Callable[[Any], str]:
    def check(value: Any) -> str:
        if not isinstance(value, str):
            raise fail(f"expected a string, got {describe(value)}")
        if value not in options:
            raise fail(f"unknown {what} {value!r} (choose {', '.join(options)})")
        return value

    return check


def _px4_name(value: str) -> str:
    if not _PX4_PARAM.match(value):
        raise fail("not a PX4 parameter name (1 to 16 letters, digits or _)")
    return value


def _obstacle_list(value: Any) -> Any:
    if not isinstance(value, list | tuple):
        raise fail(f"expected a list of tables ([[obstacles]]), got {describe(value)}")
    return value


_Str = Annotated[str, Strict()]
_Count = Annotated[int, Strict(), Field(ge=1, le=MAX_VEHICLES)]
_Seed = Annotated[int, Strict(), Field(ge=0)]
_Strategy = Annotated[str, BeforeValidator(_choice(STRATEGIES, "strategy"))]
_Mode = Annotated[ControlMode, BeforeValidator(_choice(CONTROL_MODES, "mode"))]
_Shape = Annotated[str, BeforeValidator(_choice(SHAPES, "shape"))]


class _Arena(Table):
    name: _Str | None = None
    bounds: BoundsTable | None = None


class _Vehicles(Table):
    count: _Count
    homes: Points2
    starts: Points3
    params: dict[Annotated[_Str, BeforeValidator(_px4_name)], Number] = {}


class _Formation(Table):
    shape: _Shape = "auto"
    size: Positive = 1.0


class _Strategy_(Table):
    name: _Strategy = "pso"
    params: dict[str, Any] = {}


class _Control(Table):
    mode: _Mode = "position"


class _Limits(Table):
    v_max: Positive = LimitsSpec.v_max
    a_max: Positive = LimitsSpec.a_max
    dt: Positive = LimitsSpec.dt


class _Capture(Table):
    radius: Positive = CaptureSpec.radius
    hold_s: NonNegative = CaptureSpec.hold_s


class ScenarioTable(Table):
    """A scenario file, as read; :func:`scenario_from_dict` adds the checks across tables."""

    name: _Str | None = None
    description: _Str = ""
    seed: _Seed = 0
    speed_factor: Positive = 1.0
    time_limit_s: Positive = 60.0
    arena: _Arena = _Arena()
    vehicles: _Vehicles
    target: TargetTable
    obstacles: Annotated[tuple[ObstacleTable, ...], BeforeValidator(_obstacle_list)] = ()
    formation: _Formation = _Formation()
    strategy: _Strategy_ = _Strategy_()
    control: _Control = _Control()
    limits: _Limits = _Limits()
    capture: _Capture = _Capture()


_OVERRIDES: dict[str, TypeAdapter[Any]] = {
    "strategy.name": TypeAdapter(_Strategy),
    "control.mode": TypeAdapter(_Mode),
    "speed_factor": TypeAdapter(Positive),
    "seed": TypeAdapter(_Seed),
}


def _override(key: str, value: Any) -> Any:
    try:
        return _OVERRIDES[key].validate_python(value)
    except ValidationError as exc:
        raise ScenarioError("override", key, problem(exc, value)[1]) from None


# ---------------------------------------------------------------------------------------------
# loading


def sanitise_arena_name(name: str) -> str:
    """A usable zenoh key chunk from a scenario name (forbidden characters and whitespace
    become ``_``)."""
    out = _FORBIDDEN_IN_CHUNK.sub("_", name.strip()).strip("_")
    return out or "arena"


def _check_separation(source: str, points: np.ndarray, name: str, minimum: float) -> None:
    if len(points) < 2:
        return
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    i_upper = np.triu_indices(len(points), 1)
    close = d[i_upper] < minimum - 1e-9
    if np.any(close):
        k = int(np.argmax(close))
        i, j = int(i_upper[0][k]), int(i_upper[1][k])
        raise ScenarioError(
            source,
            f"vehicles.{name}[{j}]",
            f"{d[i, j]:.2f} m from vehicles.{name}[{i}], must be at least {minimum:g} m apart",
        )


def _check_target_in_bounds(source: str, target: Any, bounds: Bounds) -> None:
    motion = target.motion
    if motion == "static":
        if not bounds.contains(target.position):
            where = _fmt_point(target.position)
            raise ScenarioError(source, "target.position", f"{where} is outside the arena bounds")
    elif motion == "circle":
        c = np.asarray(target.centre, dtype=float)
        r = float(target.radius)
        if not (bounds.contains(c - [r, r, 0.0]) and bounds.contains(c + [r, r, 0.0])):
            raise ScenarioError(
                source,
                "target.radius",
                f"the circle (centre {_fmt_point(c)}, radius {r:g}) leaves the arena bounds",
            )
    elif motion == "waypoints":
        for i, p in enumerate(target.waypoints):
            if not bounds.contains(p):
                raise ScenarioError(
                    source, f"target.waypoints[{i}]", f"{_fmt_point(p)} is outside the arena bounds"
                )
    # evasive: world_emulator.schema checks the start


def _check_target_clear(source: str, target: Any, obstacles: Sequence[Obstacle]) -> None:
    """The target (its whole path: static point, circle, waypoints, evasive start) may not
    be inside an obstacle (moving ones: at t = 0): its formation would be unreachable."""
    motion = target.motion
    if motion == "static":
        key, pts = "target.position", np.array([target.position], dtype=float)
    elif motion == "circle":
        a = np.linspace(0.0, 2.0 * np.pi, 73)
        c = np.asarray(target.centre, dtype=float)
        r = float(target.radius)
        ring = np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a), np.full_like(a, c[2])], 1)
        key, pts = "target.centre", ring
    elif motion == "waypoints":
        key, pts = "target.waypoints", np.asarray(target.waypoints, dtype=float)
    else:
        key, pts = "target.start", np.array([target.start], dtype=float)
    for obstacle in obstacles:
        inside = np.flatnonzero(signed_distance(from_payload(obstacle), pts) < 0.0)
        if inside.size:
            where = f"{key}[{int(inside[0])}]" if motion == "waypoints" else key
            what = "the circle passes" if motion == "circle" else "it is"
            raise ScenarioError(source, where, f"{what} inside obstacle {obstacle.id!r}")


def _param_problem(name: str, value: float) -> str | None:
    """What is wrong with a vehicle parameter for the emulator (None if nothing)."""
    if not math.isfinite(value):
        return f"must be finite, got {value}"
    try:
        ParamStore().set(name, value)
    except ParamError as exc:
        return str(exc).removeprefix(f"{name}: ")
    return None


def _strategy_problem(source: str, name: str, params: Mapping[str, Any]) -> None:
    try:
        strategy_params(name, params)
    except StrategyParamsError as exc:
        raise ScenarioError(source, exc.key, exc.problem) from None
    except StrategyUnavailable as exc:
        raise ScenarioError(source, "strategy.name", str(exc)) from None


def scenario_from_dict(d: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
    """Validate a scenario table (as parsed from TOML); raise ScenarioError."""
    source = str(source)
    try:
        table = ScenarioTable.model_validate(d)
    except ValidationError as exc:
        raise ScenarioError(source, *problem(exc, d)) from None

    stem = Path(source).stem if source not in ("", "<scenario>") else "scenario"
    name = table.name if table.name is not None else stem
    if not name.strip():
        raise ScenarioError(source, "name", "must not be empty")
    arena_name = table.arena.name if table.arena.name is not None else sanitise_arena_name(name)
    try:
        validate_chunk(arena_name, "arena")
    except InvalidName as exc:
        raise ScenarioError(source, "arena.name", f"not a valid key chunk: {exc}") from None

    # the world: one parse (the tables above), then what needs more than one key
    try:
        world = world_from_tables(table.arena.bounds, table.target, table.obstacles)
    except WorldError as exc:
        key = f"arena.{exc.key}" if exc.key.startswith("bounds") else exc.key
        raise ScenarioError(source, key, exc.problem) from None
    bounds = world.bounds
    _check_target_in_bounds(source, table.target, bounds)
    _check_target_clear(source, table.target, world.obstacles)
    if not SPEED_FACTOR_MIN <= table.speed_factor <= SPEED_FACTOR_MAX:
        raise ScenarioError(
            source,
            "speed_factor",
            f"must be in {SPEED_FACTOR_MIN:g}..{SPEED_FACTOR_MAX:g}, got {table.speed_factor:g}",
        )

    # vehicles ---------------------------------------------------------------------------
    veh = table.vehicles
    count, homes, starts = veh.count, veh.homes, veh.starts
    if count > SITL_MAX_VEHICLES:
        raise ScenarioError(
            source,
            "vehicles.count",
            f"at most {SITL_MAX_VEHICLES} on PX4 SITL's port plan (vehicle i sends to "
            f"14540+i, which is vehicle i-{SITL_MAX_VEHICLES}'s own port), got {count}",
        )
    for pname, value in veh.params.items():
        why = _param_problem(pname, value)
        if why is not None:
            raise ScenarioError(source, f"vehicles.params.{pname}", why)
    if len(homes) != count:
        raise ScenarioError(
            source, "vehicles.count", f"{len(homes)} homes given for {count} vehicles"
        )
    if len(starts) != count:
        raise ScenarioError(
            source, "vehicles.count", f"{len(starts)} starts given for {count} vehicles"
        )
    lo, hi = bounds.lower, bounds.upper
    for i, h in enumerate(homes):
        if not (lo[0] <= h[0] <= hi[0] and lo[1] <= h[1] <= hi[1]):
            raise ScenarioError(
                source, f"vehicles.homes[{i}]", f"{_fmt_point(h)} is outside the arena bounds"
            )
    for i, st in enumerate(starts):
        if not st[2] > 0.0:
            raise ScenarioError(
                source, f"vehicles.starts[{i}]", f"z must be > 0 (above the ground), got {st[2]:g}"
            )
        if not bounds.contains(st):
            raise ScenarioError(
                source, f"vehicles.starts[{i}]", f"{_fmt_point(st)} is outside the arena bounds"
            )
    minimum = 2.0 * VEHICLE_RADIUS_M
    _check_separation(source, np.asarray(homes, dtype=float).reshape(-1, 2), "homes", minimum)
    _check_separation(source, np.asarray(starts, dtype=float).reshape(-1, 3), "starts", minimum)
    for obstacle in world.obstacles:
        geometry = from_payload(obstacle)
        for what, pts in (("homes", [(*h, 0.0) for h in homes]), ("starts", starts)):
            sd = signed_distance(geometry, np.asarray(pts, dtype=float))
            inside = np.flatnonzero(sd < VEHICLE_RADIUS_M)
            if inside.size:
                raise ScenarioError(
                    source,
                    f"vehicles.{what}[{int(inside[0])}]",
                    f"inside obstacle {obstacle.id!r} (closer than {VEHICLE_RADIUS_M:g} m "
                    f"to its surface)",
                )

    # formation, strategy ----------------------------------------------------------------
    shape = table.formation.shape
    try:
        resolve_shape(shape, count)
    except ValueError:
        raise ScenarioError(
            source,
            "formation.shape",
            f"{shape!r} has {PLATONIC_SIZES.get(shape, '?')} vertices but there are "
            f"{count} vehicles (use auto or spread)",
        ) from None
    _strategy_problem(source, table.strategy.name, table.strategy.params)

    raw = dict(d)
    return Scenario(
        name=name,
        description=table.description,
        seed=table.seed,
        speed_factor=float(table.speed_factor),
        time_limit_s=float(table.time_limit_s),
        arena=ArenaSpec(arena_name, bounds),
        vehicles=VehiclesSpec(
            count,
            tuple((float(h[0]), float(h[1])) for h in homes),
            tuple((float(p[0]), float(p[1]), float(p[2])) for p in starts),
            dict(veh.params),
        ),
        target=copy.deepcopy(dict(raw["target"])),
        obstacles=tuple(copy.deepcopy(dict(o)) for o in raw.get("obstacles", ())),
        formation=Formation(shape, float(table.formation.size)),
        strategy=StrategySpec(table.strategy.name, copy.deepcopy(dict(table.strategy.params))),
        control=ControlSpec(table.control.mode),
        limits=LimitsSpec(*(float(v) for v in (table.limits.v_max, table.limits.a_max,
                                                table.limits.dt))),
        capture=CaptureSpec(float(table.capture.radius), float(table.capture.hold_s)),
        world=world,
        source=source,
    )


_TOML_POSITION = re.compile(r"\s*\((?:at line (?P<line>\d+), column \d+|at end of document)\)$")


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file; raise ScenarioError."""
    source = str(path)
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except OSError as exc:
        raise ScenarioError(source, "cannot read", exc.strerror or str(exc)) from None
    except UnicodeDecodeError:
        raise ScenarioError(source, "cannot read", "not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = str(exc)
        m = _TOML_POSITION.search(message)
        if m and m.group("line"):
            line = int(m.group("line"))
        else:
            line = max(text.count("\n") + (0 if text.endswith("\n") else 1), 1)
        raise ScenarioError(source, f"line {line}", _TOML_POSITION.sub("", message)) from None
    return scenario_from_dict(data, source)


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios (``mission/scenarios/*.toml``), sorted."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def find_scenario(name_or_path: str | Path) -> Path:
    """The file for a shipped scenario name (``"fig5"``) or an existing path.

    A string that names an existing file wins; otherwise a shipped name; otherwise
    ScenarioError ``"<name>: cannot read: ..."``."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    text = str(name_or_path)
    shipped = SCENARIO_DIR / f"{p.stem if p.suffix == '.toml' else text}.toml"
    if "/" not in text and "\\" not in text and shipped.is_file():
        return shipped
    if p.exists():
        raise ScenarioError(text, "cannot read", "not a file")
    raise ScenarioError(
        text,
        "cannot read",
        f"no such file, and no shipped scenario of that name "
        f"(shipped: {', '.join(list_scenarios())})",
    )
