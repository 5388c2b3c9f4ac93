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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gcs.hunt.formation import PLATONIC_SIZES, SHAPES, Formation, resolve_shape
from gcs.hunt.obstacles import from_payload, signed_distance
from protocol.keys import InvalidName, validate_chunk
from protocol.payloads import Vec3
from world_emulator.world import Bounds, WorldDescription, WorldError

STRATEGIES: tuple[str, ...] = ("pso", "flocking", "sliding_mode")
CONTROL_MODES: tuple[str, ...] = ("position", "attitude")
VEHICLE_RADIUS_M = 0.25
MAX_VEHICLES = 255  # MAVLink system ids 1..255
SCENARIO_DIR = Path(__file__).resolve().parent / "shipped"

_TOP_KEYS = (
    "name",
    "description",
    "seed",
    "speed_factor",
    "time_limit_s",
    "arena",
    "vehicles",
    "target",
    "obstacles",
    "formation",
    "strategy",
    "control",
    "limits",
    "capture",
)
_PX4_PARAM = re.compile(r"^[A-Za-z0-9_]{1,16}$")
_FORBIDDEN_IN_CHUNK = re.compile(r"[/*$#?\s]+")


class ScenarioError(ValueError):
    """A scenario that cannot be run. ``str()`` is one line: ``"<file>: <key>: <problem>"``."""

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
    name: str = "pso"
    params: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ControlSpec:
    mode: str = "position"


@dataclass(frozen=True)
class LimitsSpec:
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
        r = _Reader("override")
        changes: dict[str, Any] = {}
        if strategy is not None:
            name = r.choice(strategy, "strategy.name", STRATEGIES, "strategy")
            params = self.strategy.params if name == self.strategy.name else {}
            changes["strategy"] = StrategySpec(name, params)
        if control is not None:
            changes["control"] = ControlSpec(
                r.choice(control, "control.mode", CONTROL_MODES, "mode")
            )
        if speed_factor is not None:
            changes["speed_factor"] = r.number(speed_factor, "speed_factor", positive=True)
        if seed is not None:
            changes["seed"] = r.integer(seed, "seed", minimum=0)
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
# value readers


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list | tuple):
        return "a list"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _fmt_point(p: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in p) + "]"


class _Reader:
    """Typed reads that raise ScenarioError naming ``source`` and the key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, problem: str) -> ScenarioError:
        return ScenarioError(self.source, key, problem)

    def table(self, value: Any, key: str, allowed: Sequence[str]) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(key, f"expected a table, got {_describe(value)}")
        for k in value:
            if k not in allowed:
                raise self.fail(f"{key}.{k}" if key else str(k), "unknown key")
        return value

    def number(
        self,
        value: Any,
        key: str,
        *,
        positive: bool = False,
        non_negative: bool = False,
    ) -> float:
        if not _is_number(value):
            raise self.fail(key, f"expected a number, got {_describe(value)}")
        out = float(value)
        if not math.isfinite(out):
            raise self.fail(key, f"must be finite, got {out:g}")
        if positive and not out > 0.0:
            raise self.fail(key, f"must be > 0, got {out:g}")
        if non_negative and out < 0.0:
            raise self.fail(key, f"must be >= 0, got {out:g}")
        return out

    def integer(
        self, value: Any, key: str, *, minimum: int | None = None, maximum: int | None = None
    ) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"expected an integer, got {_describe(value)}")
        if minimum is not None and value < minimum:
            raise self.fail(key, f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise self.fail(key, f"must be <= {maximum}, got {value}")
        return int(value)

    def string(self, value: Any, key: str, *, non_empty: bool = True) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"expected a string, got {_describe(value)}")
        if non_empty and not value.strip():
            raise self.fail(key, "must not be empty")
        return value

    def choice(self, value: Any, key: str, options: Sequence[str], what: str) -> str:
        self.string(value, key)
        if value not in options:
            raise self.fail(key, f"unknown {what} {value!r} (choose {', '.join(options)})")
        return value

    def point(self, value: Any, key: str, n: int) -> tuple[float, ...]:
        if not isinstance(value, list | tuple):
            raise self.fail(key, f"expected {n} numbers, got {_describe(value)}")
        if len(value) != n:
            raise self.fail(key, f"expected {n} numbers, got {len(value)}")
        return tuple(self.number(v, f"{key}[{j}]") for j, v in enumerate(value))

    def points(self, value: Any, key: str, n: int) -> tuple[tuple[float, ...], ...]:
        if not isinstance(value, list | tuple):
            what = "[x, y]" if n == 2 else "[x, y, z]"
            raise self.fail(key, f"expected a list of {what} points, got {_describe(value)}")
        return tuple(self.point(p, f"{key}[{i}]", n) for i, p in enumerate(value))

    def numbers_in(self, value: Any, key: str) -> None:
        """In a world table (target, obstacle): every list item (at any depth) must be a real
        number or a list (world_emulator.world converts with float(), which would take true or
        "1.5"), and no value but ``planar`` may be a boolean."""
        if isinstance(value, Mapping):
            for k, v in value.items():
                if isinstance(v, bool) and k != "planar":
                    raise self.fail(f"{key}.{k}", f"expected a number, got {_describe(v)}")
                self.numbers_in(v, f"{key}.{k}" if key else str(k))
        elif isinstance(value, list | tuple):
            for j, v in enumerate(value):
                if isinstance(v, list | tuple | Mapping):
                    self.numbers_in(v, f"{key}[{j}]")
                else:
                    self.number(v, f"{key}[{j}]")


# ---------------------------------------------------------------------------------------------
# loading


def sanitise_arena_name(name: str) -> str:
    """A usable zenoh key chunk from a scenario name (forbidden characters and whitespace
    become ``_``)."""
    out = _FORBIDDEN_IN_CHUNK.sub("_", name.strip()).strip("_")
    return out or "arena"


_UNKNOWN_KEYS = re.compile(r"^(?P<key>[^:]*): unknown key\(s\) (?P<names>.+)$")


def _world_error(r: _Reader, exc: WorldError) -> ScenarioError:
    text = str(exc)
    m = _UNKNOWN_KEYS.match(text)
    if m:
        first = m.group("names").split(", ")[0]
        key = m.group("key")
        return r.fail(f"{key}.{first}" if key != "world" else first, "unknown key")
    key, sep, problem = text.partition(": ")
    if not sep:
        # e.g. "obstacles[0].id 'a/b' must not contain /"
        first, _, rest = text.partition(" ")
        if first.startswith(("target", "obstacles", "bounds")) and rest:
            key, problem = first, rest
        else:
            key, problem = "world", text
    if key.startswith("bounds"):
        key = "arena." + key
    return r.fail(key, problem)


def _check_separation(r: _Reader, points: np.ndarray, name: str, minimum: float) -> None:
    if len(points) < 2:
        return
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    i_upper = np.triu_indices(len(points), 1)
    close = d[i_upper] < minimum - 1e-9
    if np.any(close):
        k = int(np.argmax(close))
        i, j = int(i_upper[0][k]), int(i_upper[1][k])
        raise r.fail(
            f"vehicles.{name}[{j}]",
            f"{d[i, j]:.2f} m from vehicles.{name}[{i}], must be at least {minimum:g} m apart",
        )


def _check_target_in_bounds(r: _Reader, target: Mapping[str, Any], bounds: Bounds) -> None:
    motion = target.get("motion", "static")
    if motion == "static":
        p = target["position"]
        if not bounds.contains(p):
            raise r.fail("target.position", f"{_fmt_point(p)} is outside the arena bounds")
    elif motion == "circle":
        c = np.asarray(target["centre"], dtype=float)
        radius = float(target["radius"])
        lo = c - np.array([radius, radius, 0.0])
        hi = c + np.array([radius, radius, 0.0])
        if not (bounds.contains(lo) and bounds.contains(hi)):
            raise r.fail(
                "target.radius",
                f"the circle (centre {_fmt_point(c)}, radius {radius:g}) leaves the arena bounds",
            )
    elif motion == "waypoints":
        for i, p in enumerate(target["waypoints"]):
            if not bounds.contains(p):
                raise r.fail(
                    f"target.waypoints[{i}]", f"{_fmt_point(p)} is outside the arena bounds"
                )
    # evasive: world_emulator.world checks the start


def scenario_from_dict(d: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
    """Validate a scenario table (as parsed from TOML); raise ScenarioError."""
    r = _Reader(str(source))
    d = r.table(d, "", _TOP_KEYS)

    stem = Path(str(source)).stem if str(source) not in ("", "<scenario>") else "scenario"
    name = r.string(d.get("name", stem), "name")
    description = r.string(d.get("description", ""), "description", non_empty=False)
    seed = r.integer(d.get("seed", 0), "seed", minimum=0)
    speed_factor = r.number(d.get("speed_factor", 1.0), "speed_factor", positive=True)
    time_limit_s = r.number(d.get("time_limit_s", 60.0), "time_limit_s", positive=True)

    # arena and world --------------------------------------------------------------------
    arena_d = r.table(d.get("arena", {}), "arena", ("name", "bounds"))
    arena_name = arena_d.get("name", sanitise_arena_name(name))
    r.string(arena_name, "arena.name", non_empty=False)
    try:
        validate_chunk(arena_name, "arena")
    except InvalidName as exc:
        raise r.fail("arena.name", f"not a valid key chunk: {exc}") from None
    world_d: dict[str, Any] = {}
    if "bounds" in arena_d:
        bounds_d = r.table(arena_d["bounds"], "arena.bounds", ("lower", "upper"))
        for k in ("lower", "upper"):
            if k not in bounds_d:
                raise r.fail(f"arena.bounds.{k}", "missing")
            r.point(bounds_d[k], f"arena.bounds.{k}", 3)
        world_d["bounds"] = bounds_d
    if "target" not in d:
        raise r.fail("target", "missing")
    target_d = d["target"]
    if not isinstance(target_d, Mapping):
        raise r.fail("target", f"expected a table, got {_describe(target_d)}")
    r.numbers_in(target_d, "target")
    world_d["target"] = target_d
    obstacles_raw = d.get("obstacles", [])
    if not isinstance(obstacles_raw, list | tuple):
        raise r.fail(
            "obstacles",
            f"expected a list of tables ([[obstacles]]), got {_describe(obstacles_raw)}",
        )
    seen: dict[str, int] = {}
    for i, o in enumerate(obstacles_raw):
        key = f"obstacles[{i}]"
        if not isinstance(o, Mapping):
            raise r.fail(key, f"expected a table, got {_describe(o)}")
        r.numbers_in(o, key)
        oid = o.get("id")
        if isinstance(oid, str | int) and not isinstance(oid, bool):
            if str(oid) in seen:
                raise r.fail(
                    f"{key}.id", f"duplicate id {str(oid)!r} (also obstacles[{seen[str(oid)]}])"
                )
            seen[str(oid)] = i
    world_d["obstacles"] = list(obstacles_raw)
    try:
        world = WorldDescription.from_dict(world_d)
    except WorldError as exc:
        raise _world_error(r, exc) from None
    bounds = world.bounds
    _check_target_in_bounds(r, target_d, bounds)

    # vehicles ---------------------------------------------------------------------------
    if "vehicles" not in d:
        raise r.fail("vehicles", "missing")
    veh = r.table(d["vehicles"], "vehicles", ("count", "homes", "starts", "params"))
    for k in ("count", "homes", "starts"):
        if k not in veh:
            raise r.fail(f"vehicles.{k}", "missing")
    count = r.integer(veh["count"], "vehicles.count", minimum=1, maximum=MAX_VEHICLES)
    homes = r.points(veh["homes"], "vehicles.homes", 2)
    starts = r.points(veh["starts"], "vehicles.starts", 3)
    params_d = veh.get("params", {})
    if not isinstance(params_d, Mapping):
        raise r.fail("vehicles.params", f"expected a table, got {_describe(params_d)}")
    params: dict[str, float] = {}
    for k, v in params_d.items():
        key = f"vehicles.params.{k}"
        if not _PX4_PARAM.match(k):
            raise r.fail(key, "not a PX4 parameter name (1 to 16 letters, digits or _)")
        if not _is_number(v):
            raise r.fail(key, f"expected a number, got {_describe(v)}")
        r.number(v, key)
        params[k] = v
    if len(homes) != count:
        raise r.fail("vehicles.count", f"{len(homes)} homes given for {count} vehicles")
    if len(starts) != count:
        raise r.fail("vehicles.count", f"{len(starts)} starts given for {count} vehicles")
    lo, hi = bounds.lower, bounds.upper
    for i, h in enumerate(homes):
        if not (lo[0] <= h[0] <= hi[0] and lo[1] <= h[1] <= hi[1]):
            raise r.fail(f"vehicles.homes[{i}]", f"{_fmt_point(h)} is outside the arena bounds")
    for i, s in enumerate(starts):
        if not s[2] > 0.0:
            raise r.fail(f"vehicles.starts[{i}]", f"z must be > 0 (above the ground), got {s[2]:g}")
        if not bounds.contains(s):
            raise r.fail(f"vehicles.starts[{i}]", f"{_fmt_point(s)} is outside the arena bounds")
    minimum = 2.0 * VEHICLE_RADIUS_M
    _check_separation(r, np.asarray(homes, dtype=float).reshape(-1, 2), "homes", minimum)
    _check_separation(r, np.asarray(starts, dtype=float).reshape(-1, 3), "starts", minimum)
    for obstacle in world.obstacles:
        shape = from_payload(obstacle)
        for name_, pts in (("homes", [(*h, 0.0) for h in homes]), ("starts", starts)):
            sd = signed_distance(shape, np.asarray(pts, dtype=float))
            inside = np.flatnonzero(sd < VEHICLE_RADIUS_M)
            if inside.size:
                raise r.fail(
                    f"vehicles.{name_}[{int(inside[0])}]",
                    f"inside obstacle {obstacle.id!r} (closer than {VEHICLE_RADIUS_M:g} m "
                    f"to its surface)",
                )

    # formation, strategy, control, limits, capture ---------------------------------------
    form_d = r.table(d.get("formation", {}), "formation", ("shape", "size"))
    shape = r.choice(form_d.get("shape", "auto"), "formation.shape", SHAPES, "shape")
    size = r.number(form_d.get("size", 1.0), "formation.size", positive=True)
    try:
        resolve_shape(shape, count)
    except ValueError:
        raise r.fail(
            "formation.shape",
            f"{shape!r} has {PLATONIC_SIZES.get(shape, '?')} vertices but there are "
            f"{count} vehicles (use auto or spread)",
        ) from None
    formation = Formation(shape, size)

    strat_d = r.table(d.get("strategy", {}), "strategy", ("name", "params"))
    strategy_name = r.choice(strat_d.get("name", "pso"), "strategy.name", STRATEGIES, "strategy")
    strategy_params = strat_d.get("params", {})
    if not isinstance(strategy_params, Mapping):
        raise r.fail("strategy.params", f"expected a table, got {_describe(strategy_params)}")

    ctrl_d = r.table(d.get("control", {}), "control", ("mode",))
    mode = r.choice(ctrl_d.get("mode", "position"), "control.mode", CONTROL_MODES, "mode")

    lim_d = r.table(d.get("limits", {}), "limits", ("v_max", "a_max", "dt"))
    defaults = LimitsSpec()
    limits = LimitsSpec(
        v_max=r.number(lim_d.get("v_max", defaults.v_max), "limits.v_max", positive=True),
        a_max=r.number(lim_d.get("a_max", defaults.a_max), "limits.a_max", positive=True),
        dt=r.number(lim_d.get("dt", defaults.dt), "limits.dt", positive=True),
    )
    cap_d = r.table(d.get("capture", {}), "capture", ("radius", "hold_s"))
    cap_defaults = CaptureSpec()
    capture = CaptureSpec(
        radius=r.number(cap_d.get("radius", cap_defaults.radius), "capture.radius", positive=True),
        hold_s=r.number(
            cap_d.get("hold_s", cap_defaults.hold_s), "capture.hold_s", non_negative=True
        ),
    )

    return Scenario(
        name=name,
        description=description,
        seed=seed,
        speed_factor=speed_factor,
        time_limit_s=time_limit_s,
        arena=ArenaSpec(arena_name, bounds),
        vehicles=VehiclesSpec(
            count,
            tuple((float(h[0]), float(h[1])) for h in homes),
            tuple((float(s[0]), float(s[1]), float(s[2])) for s in starts),
            params,
        ),
        target=copy.deepcopy(dict(target_d)),
        obstacles=tuple(copy.deepcopy(dict(o)) for o in obstacles_raw),
        formation=formation,
        strategy=StrategySpec(strategy_name, copy.deepcopy(dict(strategy_params))),
        control=ControlSpec(mode),
        limits=limits,
        capture=capture,
        world=world,
        source=str(source),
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
