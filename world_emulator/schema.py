"""The schema of world files (pydantic): what a world JSON file, and a scenario's
``[arena.bounds]``, ``[target]`` and ``[[obstacles]]`` tables, may hold.

The models here only read tables: unknown keys are errors (typos), booleans are not
numbers (integers are), every number is finite, target motions and obstacle kinds are
discriminated unions on ``motion`` (``static`` when absent) and ``kind``. :func:`parse_world`
turns a validated table into the pure :class:`world_emulator.world.WorldDescription`, with
the checks that need more than one key (the evasive start and the moving obstacles inside
the bounds, unique obstacle ids). Every problem is one :class:`WorldError` whose key is a
dotted path with ``[i]`` for list items (``obstacles[1].kind``).

:func:`problem` turns pydantic's first error into that ``(key, problem)`` pair; the scenario
schema (``mission.scenario.schema``) composes these models and uses it too.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Annotated, Any, Literal

from pydantic import (
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    ValidationError,
    model_validator,
)
from pydantic_core import PydanticCustomError

from protocol.keys import InvalidName, validate_chunk
from protocol.payloads import Obstacle, PayloadError, Vec3
from world_emulator.world import (
    Bounds,
    CircleTarget,
    EvasiveTarget,
    StaticTarget,
    TargetMotion,
    WaypointLoopTarget,
    WorldDescription,
    WorldError,
)

MOTIONS: tuple[str, ...] = ("static", "circle", "waypoints", "evasive")
KINDS: tuple[str, ...] = ("cylinder", "sphere", "box")
_EPS = 1e-9

# ---------------------------------------------------------------------------------------------
# problems: pydantic's errors as one (key, problem) pair


def describe(value: Any) -> str:
    """A value as a file's reader would write it: ``true``, ``'a'``, ``a table``, ``1.5``."""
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


def fail(problem: str) -> PydanticCustomError:
    """An error carrying ``problem`` verbatim (raise it inside a validator)."""
    return PydanticCustomError("problem", "{problem}", {"problem": problem})


def _fmt(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _key(loc: Sequence[str | int], data: Any) -> str:
    """The dotted key of a pydantic location, without the union tags pydantic inserts
    (``("target", "circle", "radius")`` -> ``target.radius``): a name that is not a key of
    the input table at that point (and not the last one) is a tag."""
    parts: list[str] = []
    node = data
    last = len(loc) - 1
    for i, item in enumerate(loc):
        if isinstance(item, int):
            parts.append(f"[{item}]")
            node = node[item] if isinstance(node, list | tuple) and item < len(node) else None
            continue
        if item == "[key]":  # a dict key's own error: the key is the previous part
            continue
        if isinstance(node, Mapping) and i < last:
            tags = (node.get("motion", "static"), node.get("kind"))
            if item not in node or (item in MOTIONS + KINDS and item in tags):
                continue
        parts.append(f".{item}" if parts else item)
        node = node.get(item) if isinstance(node, Mapping) else None
    return "".join(parts)


def _value_at(loc: Sequence[str | int], data: Any) -> Any:
    node = data
    for item in loc:
        if isinstance(node, Mapping) and item in node:
            node = node[item]
        elif isinstance(node, list | tuple) and isinstance(item, int) and item < len(node):
            node = node[item]
    return node


def problem(exc: ValidationError, data: Any) -> tuple[str, str]:
    """``(key, problem)`` for the first error of a validation of ``data``."""
    err = exc.errors(include_url=False)[0]
    kind, loc, value, ctx = err["type"], err["loc"], err.get("input"), err.get("ctx") or {}
    key = _key(loc, data)
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        tag_key = str(ctx.get("discriminator", "")).strip("'\"")
        key = f"{key}.{tag_key}" if key else tag_key
        if kind == "union_tag_not_found":
            return key, "missing"
        options = MOTIONS if tag_key == "motion" else KINDS
        tag = value.get(tag_key) if isinstance(value, Mapping) else ctx.get("tag")
        return key, f"expected one of {', '.join(options)}, got {describe(tag)}"
    if kind == "missing":
        return key, "missing"
    if kind == "extra_forbidden":
        return key, "unknown key"
    if kind in ("float_type", "float_parsing"):
        return key, f"expected a number, got {describe(value)}"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return key, f"expected an integer, got {describe(value)}"
    if kind == "bool_type":
        return key, f"expected true or false, got {describe(value)}"
    if kind == "string_type":
        return key, f"expected a string, got {describe(value)}"
    if kind in ("model_type", "model_attributes_type", "dict_type", "dataclass_type"):
        return key, f"expected a table, got {describe(value)}"
    if kind in ("list_type", "tuple_type"):
        return key, f"expected a list, got {describe(value)}"
    if kind == "finite_number":
        return key, f"must be finite, got {_fmt(float(value))}"
    bounds = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
              "less_than_equal": "<="}
    if kind in bounds:
        limit = next(iter(ctx.values()))
        return key, f"must be {bounds[kind]} {_fmt(limit)}, got {_fmt(value)}"
    if kind == "literal_error":
        return key, f"expected one of {ctx.get('expected', '?')}, got {describe(value)}"
    if kind == "value_error":
        return key, str(err["msg"]).removeprefix("Value error, ")
    return key, str(err["msg"])


# ---------------------------------------------------------------------------------------------
# value types


Number = Annotated[float, Strict(), AllowInfNan(False)]  # ints accepted, booleans not
Positive = Annotated[Number, Field(gt=0.0)]
NonNegative = Annotated[Number, Field(ge=0.0)]


def _shape(counts: tuple[int, ...]) -> Callable[[Any], Any]:
    want = " or ".join(str(n) for n in counts)

    def check(value: Any) -> Any:
        if not isinstance(value, list | tuple):
            raise fail(f"expected {want} numbers, got {describe(value)}")
        if len(value) not in counts:
            raise fail(f"expected {want} numbers, got {len(value)}")
        return value

    return check


def _points(n: int) -> Callable[[Any], Any]:
    def check(value: Any) -> Any:
        if not isinstance(value, list | tuple):
            what = "[x, y]" if n == 2 else "[x, y, z]"
            raise fail(f"expected a list of {what} points, got {describe(value)}")
        return value

    return check


Point2 = Annotated[tuple[Number, Number], BeforeValidator(_shape((2,)))]
Point3 = Annotated[tuple[Number, Number, Number], BeforeValidator(_shape((3,)))]
Points2 = Annotated[tuple[Point2, ...], BeforeValidator(_points(2))]
Points3 = Annotated[tuple[Point3, ...], BeforeValidator(_points(3))]
Sizes3 = Annotated[tuple[Positive, Positive, Positive], BeforeValidator(_shape((3,)))]
# a cylinder's base centre: (x, y) on the ground, or (x, y, base z)
Centre23 = Annotated[tuple[Number, ...], BeforeValidator(_shape((2, 3)))]


def _target_id(value: Any) -> str:
    if isinstance(value, int) and not isinstance(value, bool):
        value = str(value)
    if not isinstance(value, str) or not value or any(c in value for c in "/*$#?"):
        raise fail(f"not a valid name: {value!r}")
    return value


def _obstacle_id(value: Any) -> str:
    if isinstance(value, int) and not isinstance(value, bool):
        value = str(value)
    if not isinstance(value, str):
        raise fail(f"expected a string, got {describe(value)}")
    try:
        return validate_chunk(value, "id")
    except InvalidName as exc:
        raise fail(str(exc).removeprefix("id ")) from None


def _direction(value: Any) -> int:
    if isinstance(value, bool) or value not in (1, -1):
        raise fail(f"must be 1 or -1, got {value!r}")
    return int(value)


TargetId = Annotated[str, BeforeValidator(_target_id)]
ObstacleId = Annotated[str, BeforeValidator(_obstacle_id)]
Direction = Annotated[int, BeforeValidator(_direction)]


class Table(BaseModel):
    """A table of a file: unknown keys are errors; values, once read, do not change."""

    model_config = ConfigDict(extra="forbid", frozen=True)


# ---------------------------------------------------------------------------------------------
# the world's tables


class BoundsTable(Table):
    """``[arena.bounds]``: the arena box's ``lower`` and ``upper`` corners (m, ENU)."""

    lower: Point3
    upper: Point3

    @model_validator(mode="after")
    def _ordered(self) -> BoundsTable:
        lo, hi = tuple(map(float, self.lower)), tuple(map(float, self.upper))
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise fail(f"lower {lo} must be below upper {hi}")
        return self

    def bounds(self) -> Bounds:
        return Bounds(self.lower, self.upper)


class StaticTable(Table):
    """``[target]`` with ``motion = "static"``: a target standing at ``position``."""

    motion: Literal["static"] = "static"
    id: TargetId = "0"
    position: Point3


class CircleTable(Table):
    """``[target]`` with ``motion = "circle"``: a target circling ``centre``."""

    motion: Literal["circle"]
    id: TargetId = "0"
    centre: Point3
    radius: Positive
    speed: NonNegative
    phase: Number = 0.0
    direction: Direction = 1


class WaypointsTable(Table):
    """``[target]`` with ``motion = "waypoints"``: a target flying its waypoints."""

    motion: Literal["waypoints"]
    id: TargetId = "0"
    waypoints: Annotated[Points3, Field(min_length=1)]
    speed: Positive


class EvasiveTable(Table):
    """``[target]`` with ``motion = "evasive"``: a target fleeing the hunters."""

    motion: Literal["evasive"]
    id: TargetId = "0"
    start: Point3
    max_speed: NonNegative
    alert_radius: Positive | None = None
    max_accel: Positive | None = None
    planar: Annotated[bool, Strict()] = False


def _static_by_default(value: Any) -> Any:
    if isinstance(value, Mapping) and "motion" not in value:
        return {**value, "motion": "static"}
    return value


TargetTable = Annotated[
    StaticTable | CircleTable | WaypointsTable | EvasiveTable,
    Field(discriminator="motion"),
    BeforeValidator(_static_by_default),
]


class CylinderTable(Table):
    """An ``[[obstacles]]`` cylinder: base centre (x, y[, z]), radius, height."""

    kind: Literal["cylinder"]
    id: ObstacleId
    centre: Centre23
    radius: Positive
    height: Positive
    velocity: Point3 = (0.0, 0.0, 0.0)


class SphereTable(Table):
    """An ``[[obstacles]]`` sphere: centre and radius."""

    kind: Literal["sphere"]
    id: ObstacleId
    centre: Point3
    radius: Positive
    velocity: Point3 = (0.0, 0.0, 0.0)


class BoxTable(Table):
    """An ``[[obstacles]]`` axis-aligned box: centre and half extents."""

    kind: Literal["box"]
    id: ObstacleId
    centre: Point3
    half_extents: Sizes3
    velocity: Point3 = (0.0, 0.0, 0.0)


ObstacleTable = Annotated[
    CylinderTable | SphereTable | BoxTable, Field(discriminator="kind")
]


class WorldTable(Table):
    """A world file: ``bounds`` (default +-50 m, 0..50 m), ``target``, ``obstacles``."""

    bounds: BoundsTable | None = None
    target: TargetTable
    obstacles: tuple[ObstacleTable, ...] = ()


# ---------------------------------------------------------------------------------------------
# tables -> the pure world


def target_motion(table: BaseModel, bounds: Bounds) -> TargetMotion:
    """The motion a validated target table describes; WorldError for an evasive start
    outside the bounds."""
    if isinstance(table, StaticTable):
        return StaticTarget(table.position)
    if isinstance(table, CircleTable):
        return CircleTarget(table.centre, table.radius, table.speed, table.phase, table.direction)
    if isinstance(table, WaypointsTable):
        return WaypointLoopTarget(table.waypoints, table.speed)
    assert isinstance(table, EvasiveTable)
    optional = {
        k: v
        for k, v in (("alert_radius", table.alert_radius), ("max_accel", table.max_accel))
        if v is not None
    }
    return EvasiveTarget(table.start, table.max_speed, bounds, planar=table.planar, **optional)


def obstacle(table: BaseModel, key: str, bounds: Bounds) -> Obstacle:
    """The Obstacle (t = 0) a validated obstacle table describes; WorldError naming ``key``
    for a moving one that does not start inside the bounds."""
    velocity: Vec3 = table.velocity  # type: ignore[attr-defined]
    try:
        if isinstance(table, CylinderTable):
            x, y, *z = table.centre
            out = Obstacle.cylinder(
                table.id, x, y, table.radius, table.height, z[0] if z else 0.0, velocity
            )
        elif isinstance(table, SphereTable):
            out = Obstacle.sphere(table.id, table.centre, table.radius, velocity)
        else:
            assert isinstance(table, BoxTable)
            out = Obstacle.box(table.id, table.centre, table.half_extents, velocity)
    except PayloadError as exc:  # pragma: no cover - the table's types rule this out
        raise WorldError(key, str(exc)) from None
    if out.is_moving:
        c, h = out.aabb_centre, out.aabb_half_size
        if any(
            c[i] - h[i] < bounds.lower[i] - _EPS or c[i] + h[i] > bounds.upper[i] + _EPS
            for i in range(3)
        ):
            raise WorldError(key, "a moving obstacle must start inside the bounds")
    return out


def world_from_tables(
    bounds: BoundsTable | None, target: BaseModel, obstacles: Sequence[BaseModel]
) -> WorldDescription:
    """The world validated tables describe; WorldError (keys from the world's root:
    ``target.start``, ``obstacles[1].id``) for what needs more than one key."""
    b = bounds.bounds() if bounds is not None else Bounds()
    seen: dict[str, int] = {}
    built = []
    for i, table in enumerate(obstacles):
        oid = table.id  # type: ignore[attr-defined]
        if oid in seen:
            raise WorldError(
                f"obstacles[{i}].id", f"duplicate id {oid!r} (also obstacles[{seen[oid]}])"
            )
        seen[oid] = i
        built.append(obstacle(table, f"obstacles[{i}]", b))
    return WorldDescription(
        target=target_motion(target, b),
        bounds=b,
        target_id=target.id,  # type: ignore[attr-defined]
        obstacles=tuple(built),
    )


def parse_world(data: Any) -> WorldDescription:
    """The world a (JSON-shaped) world table describes; one WorldError for any problem."""
    try:
        table = WorldTable.model_validate(data)
    except ValidationError as exc:
        raise WorldError(*problem(exc, data)) from None
    return world_from_tables(table.bounds, table.target, table.obstacles)


__all__ = [
    "KINDS",
    "MOTIONS",
    "BoundsTable",
    "ObstacleTable",
    "Table",
    "TargetTable",
    "WorldTable",
    "describe",
    "fail",
    "obstacle",
    "parse_world",
    "problem",
    "target_motion",
    "world_from_tables",
]
