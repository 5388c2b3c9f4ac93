"""What the reference-integrating baselines share (flocking, sliding mode).

Both baselines are acceleration laws for ideal double integrators. The
ReferenceIntegrator turns such a law into smooth setpoints, and
ReferenceStrategy holds the strategy frame around it: offline vertex
assignment, vertex offsets, setpoints pointing yaw at the target; and
params_from_mapping, which reads any strategy's parameters from a scenario's
``strategy.params`` table.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Annotated, Any, Literal, TypeVar

import numpy as np
from pydantic import (
    AllowInfNan,
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    TypeAdapter,
    create_model,
    model_validator,
)

from gcs.hunt.allocation import CostName, assign_vertices
from gcs.hunt.formation import Formation
from gcs.hunt.strategy import HunterState, Setpoint, TargetState
from gcs.hunt.trajectory import TrajectoryLimits

Arena = tuple[tuple[float, float, float], tuple[float, float, float]]
P = TypeVar("P")


def params_from_mapping(
    cls: type[P],
    overrides: Mapping[str, Any] | None,
    strategy: str = "strategy",
    *,
    exclude: Collection[str] = (),
    flatten: Collection[str] = (),
) -> P:
    """``cls()`` with fields replaced from ``overrides`` (e.g. ``scenario.strategy.params``).

    The table is read by a pydantic model made from the dataclass (:func:`params_model`):
    unknown keys are errors, numbers are finite and never booleans (an int is a float),
    an int field takes no float, a nested dataclass field takes a table, and a field's
    ``metadata`` (pydantic ``Field`` arguments, e.g. ``{"ge": 2}``) constrains it. The
    dataclass's own ``__post_init__`` checks run inside the validation, so every problem
    is one :class:`pydantic.ValidationError` (a ValueError) whose location names the key.
    ``exclude`` names fields a table may not set; the fields of each nested dataclass
    named in ``flatten`` are read at the top level. ``strategy`` is kept for callers.
    """
    # params_model is cached: its arguments must be Hashable, which mypy sees a type is, but
    # not a type[P]
    dataclass_type: type = cls
    model = params_model(dataclass_type, tuple(exclude), tuple(flatten))
    return TypeAdapter(model).validate_python(dict(overrides or {}))._built


class _ParamsTable(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    _built: Any = PrivateAttr(default=None)


_StrictFloat = Annotated[float, Strict(), AllowInfNan(False)]
_SIMPLE: dict[Any, Any] = {
    float: _StrictFloat,
    int: Annotated[int, Strict()],
    bool: Annotated[bool, Strict()],
    str: Annotated[str, Strict()],
}


def _table_type(hint: Any) -> Any:
    """The type a table value of a field with this hint is read as; None: not settable."""
    if hint in _SIMPLE:
        return _SIMPLE[hint]
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return params_model(hint)
    if typing.get_origin(hint) is Literal:
        return hint
    args = typing.get_args(hint)
    if type(None) in args and len(args) == 2:  # X | None: a table sets X
        return _table_type(next(a for a in args if a is not type(None)))
    return None


@functools.cache
def params_model(
    cls: type, exclude: tuple[str, ...] = (), flatten: tuple[str, ...] = ()
) -> type[_ParamsTable]:
    """The pydantic model of a table of ``cls``'s fields (see :func:`params_from_mapping`);
    a valid table's ``_built`` is the ``cls`` instance."""
    hints = typing.get_type_hints(cls)
    fields: dict[str, Any] = {}
    owner: dict[str, str] = {}  # flattened field -> the nested field it belongs to
    for f in dataclasses.fields(cls):
        if not f.init or f.name in exclude:
            continue
        if f.name in flatten:
            for g in dataclasses.fields(hints[f.name]):
                kind = _table_type(typing.get_type_hints(hints[f.name])[g.name])
                if g.init and kind is not None:
                    if g.name in fields:
                        raise TypeError(f"{cls.__name__}: {g.name} would be read twice")
                    fields[g.name] = (kind, Field(default=None, **g.metadata))
                    owner[g.name] = f.name
            continue
        kind = _table_type(hints[f.name])
        if kind is not None:
            fields[f.name] = (kind, Field(default=None, **f.metadata))

    def build(self: _ParamsTable) -> _ParamsTable:
        base = cls()
        changes: dict[str, Any] = {}
        nested: dict[str, dict[str, Any]] = {}
        for name in self.model_fields_set:
            value = getattr(self, name)
            value = value._built if isinstance(value, _ParamsTable) else value
            if name in owner:
                nested.setdefault(owner[name], {})[name] = value
            else:
                changes[name] = value
        for name, values in nested.items():
            changes[name] = dataclasses.replace(getattr(base, name), **values)
        self._built = dataclasses.replace(base, **changes)  # __post_init__ checks: ValueError
        return self

    return create_model(
        f"{cls.__name__}Table",
        __base__=_ParamsTable,
        # pydantic types __validators__ as plain callables, but it takes (and needs) the
        # decorator proxies that model_validator returns, as its documentation shows
        __validators__={"_build": model_validator(mode="after")(build)},  # type: ignore[dict-item]
        **fields,
    )


def clip_norm(x: np.ndarray, limit: float) -> np.ndarray:
    """Rows of ``x`` (n, 3) scaled down to norm at most ``limit``."""
    norm = np.linalg.norm(x, axis=1, keepdims=True)
    return x * np.minimum(1.0, limit / np.maximum(norm, 1e-12))


AccelFn = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


class ReferenceIntegrator:
    """Per-hunter reference ``(p_ref, v_ref)`` driven by an acceleration law.

    :meth:`advance` integrates ``law(p, v, tau) -> u`` (``tau`` seconds since
    the last call) from the previous call's time to ``t`` in sub-steps of at
    most ``max_substep`` (semi-implicit Euler), with ``|u| <= a_max`` and
    ``|v| <= v_max``, keeps the reference inside the arena and within
    ``leash`` of the measured positions, and returns ``(p_ref, v_ref, u)``.
    A new set of hunters (or the first call) restarts it from the measured
    states. Gaps longer than ``max_gap`` are integrated as ``max_gap``
    (a paused loop does not make the reference jump).
    """

    def __init__(
        self,
        limits: TrajectoryLimits,
        arena: Arena | None,
        leash: float,
        max_substep: float,
        max_gap: float,
    ) -> None:
        self.limits = limits
        self.arena = (
            None if arena is None else (np.asarray(arena[0], float), np.asarray(arena[1], float))
        )
        self.leash = leash
        self.max_substep = max_substep
        self.max_gap = max_gap
        self.reset()

    def reset(self) -> None:
        self.sysids: tuple[int, ...] | None = None
        self.t: float = 0.0
        self.p = np.zeros((0, 3))
        self.v = np.zeros((0, 3))

    def advance(
        self, t: float, hunters: Sequence[HunterState], law: AccelFn
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        sysids = tuple(h.sysid for h in hunters)
        q = np.array([h.position for h in hunters], dtype=float)
        if sysids != self.sysids:
            self.sysids = sysids
            self.t = float(t)
            self.p = q.copy()
            self.v = clip_norm(
                np.array([h.velocity for h in hunters], dtype=float), self.limits.v_max
            )
        dt = min(max(float(t) - self.t, 0.0), self.max_gap)
        self.t = max(self.t, float(t))
        k = max(1, math.ceil(dt / self.max_substep - 1e-9))
        h = dt / k
        u = np.zeros_like(self.p)
        for j in range(k if dt > 0.0 else 0):
            u = clip_norm(law(self.p, self.v, j * h), self.limits.a_max)
            self.v = clip_norm(self.v + u * h, self.limits.v_max)
            self.p = self.p + self.v * h
            self._clamp()
        # leash: never run away from the vehicle that has to track the reference
        lag = self.p - q
        dist = np.linalg.norm(lag, axis=1, keepdims=True)
        self.p = q + lag * np.minimum(1.0, self.leash / np.maximum(dist, 1e-12))
        u = clip_norm(law(self.p, self.v, dt), self.limits.a_max)  # feed-forward at t
        return self.p.copy(), self.v.copy(), u

    def _clamp(self) -> None:
        if self.arena is None:
            return
        lo, hi = self.arena
        below, above = self.p < lo, self.p > hi
        self.p = np.clip(self.p, lo, hi)
        self.v = np.where(
            below, np.maximum(self.v, 0.0), np.where(above, np.minimum(self.v, 0.0), self.v)
        )


def yaw_to_target(position: np.ndarray, target: np.ndarray) -> float | None:
    d = target[:2] - position[:2]
    return float(np.arctan2(d[1], d[0])) if float(np.hypot(*d)) > 0.1 else None


# --------------------------------------------------------------------------- flocking


class ReferenceStrategy:
    """The frame of a baseline strategy; subclasses give ``default_params`` and ``step``."""

    default_params: Any = None
    replans = 0  # a reference law, never a plan

    def __init__(
        self,
        params: Any = None,
        formation: Formation | None = None,
        limits: TrajectoryLimits | None = None,
        arena: Arena | None = None,
    ) -> None:
        self.params = params if params is not None else self.default_params()
        self.formation = formation if formation is not None else Formation()
        self.limits = limits if limits is not None else TrajectoryLimits()
        self.arena = arena
        self._ref = ReferenceIntegrator(
            self.limits, arena, self.params.leash, self.params.max_substep, max_gap=0.5
        )
        self.reset()

    def reset(self) -> None:
        self._ref.reset()
        self._sysids: tuple[int, ...] | None = None
        self._offsets = np.zeros((0, 3))  # per hunter, in sysids order

    def start_plan_later(self, delay: float) -> None:
        """Nothing to delay: the reference integrates from the hunters' own states."""

    def vertex_offsets(self) -> dict[int, np.ndarray]:
        if self._sysids is None:
            return {}
        return {s: self._offsets[i].copy() for i, s in enumerate(self._sysids)}

    def _assign_once(self, hunters: Sequence[HunterState], target: TargetState) -> None:
        """Assign vertices at the first step (offline, as the paper's baselines do)."""
        if self._sysids == tuple(h.sysid for h in hunters):
            return
        offsets = self.formation.offsets(len(hunters))
        q = np.array([h.position for h in hunters])
        cost: CostName = "cosine" if self.params.assignment_cost == "cosine" else "distance"
        assignment = assign_vertices(q, target.position + offsets, target.position, cost)
        self._sysids = tuple(h.sysid for h in hunters)
        self._offsets = offsets[assignment]

    def _follow(
        self,
        t: float,
        hunters: Sequence[HunterState],
        target: TargetState,
        law: Callable[[np.ndarray, np.ndarray, float], np.ndarray],
    ) -> list[Setpoint]:
        p_ref, v_ref, u = self._ref.advance(t, hunters, law)
        return [
            Setpoint(
                sysid=h.sysid,
                position=p_ref[i],
                velocity=v_ref[i],
                acceleration=u[i],
                yaw=yaw_to_target(p_ref[i], target.position),
            )
            for i, h in enumerate(hunters)
        ]
