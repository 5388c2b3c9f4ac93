"""Formation vertices around a target (paper section 2.1, eq. 1).

Every shape has circumradius ``size * sqrt(3)``: the distance of the paper's
tetrahedron vertices ``t + (+-l, +-l, +-l)`` from the target, so ``size`` (the
paper's ``l``) means the same stand-off distance for every shape.

Shapes and orientations (ENU, z up):

- ``tetrahedron`` (4): the paper's V1..V4, in the paper's order.
- ``octahedron`` (6): resting on a face, i.e. two horizontal triangles at
  ``z = +-R/sqrt(3)`` rotated 60 degrees against each other, so no vertex is
  directly above another (downwash).
- ``cube`` (8): ``(+-l, +-l, +-l)``; the first four are the paper's
  tetrahedron, the last four the complementary one. Four vertex pairs are
  stacked vertically 2 l apart: a downwash-prone shape.
- ``icosahedron`` (12): a vertex up; two staggered pentagon rings at
  ``z = +-R/sqrt(5)``; only the top/bottom pair is stacked (2 R apart).
- ``dodecahedron`` (20): the classic ``(+-1, +-1, +-1)``,
  ``(0, +-1/phi, +-phi)``, ``(+-1/phi, +-phi, 0)``, ``(+-phi, 0, +-1/phi)``
  times ``l`` (circumradius already ``l sqrt(3)``). Its edge is ``1.24 l``:
  with ``l = 1`` the hunters sit closer than a typical avoidance radius.
- ``cube_tilted``, ``icosahedron_tilted``, ``dodecahedron_tilted``: the same solids
  turned (about z, then tilted about y, :data:`TILTS`) so that no vertex is above
  another: the smallest horizontal gap between two vertices is 1.17 l, 0.71 l and
  0.64 l (the upright cube and dodecahedron stack pairs 2 l apart, the icosahedron its
  poles). For large swarms: no hunter holds its vertex in another's downwash, and
  hunters landing straight down from their vertices do not land on each other.
- ``spread`` (any n >= 1): a Fibonacci sphere, an even spread; n = 1 is one
  point straight above the target.
- ``auto``: the platonic solid for n in {4, 6, 8, 12, 20}, else ``spread``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SQRT3 = float(np.sqrt(3.0))
PHI = (1.0 + np.sqrt(5.0)) / 2.0

PLATONIC_SIZES: dict[str, int] = {
    "tetrahedron": 4,
    "octahedron": 6,
    "cube": 8,
    "icosahedron": 12,
    "dodecahedron": 20,
}
_AUTO_BY_N = {n: name for name, n in PLATONIC_SIZES.items()}
# (yaw about z, then tilt about y), degrees: found by a search over both angles for the
# largest smallest horizontal gap between two vertices (rounded to 0.1 degree)
TILTS: dict[str, tuple[str, float, float]] = {
    "cube_tilted": ("cube", 35.7, 35.9),
    "icosahedron_tilted": ("icosahedron", 143.7, 11.9),
    "dodecahedron_tilted": ("dodecahedron", 179.6, 31.8),
}
PLATONIC_SIZES.update({name: PLATONIC_SIZES[base] for name, (base, _, _) in TILTS.items()})
SHAPES: tuple[str, ...] = ("auto", "spread", *PLATONIC_SIZES)


def _tetrahedron() -> np.ndarray:
    return np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)


def _cube() -> np.ndarray:
    return np.vstack([_tetrahedron(), -_tetrahedron()])


def _octahedron() -> np.ndarray:
    r_h = SQRT3 * np.sqrt(2.0 / 3.0)
    z = SQRT3 / np.sqrt(3.0)
    az = np.deg2rad(np.array([0.0, 120.0, 240.0]))
    upper = np.column_stack([r_h * np.cos(az), r_h * np.sin(az), np.full(3, z)])
    lower = np.column_stack([r_h * np.cos(az + np.pi / 3), r_h * np.sin(az + np.pi / 3),
                             np.full(3, -z)])
    return np.vstack([upper, lower])


def _icosahedron() -> np.ndarray:
    r_h = 2.0 * SQRT3 / np.sqrt(5.0)
    z = SQRT3 / np.sqrt(5.0)
    az = 2.0 * np.pi * np.arange(5) / 5.0
    upper = np.column_stack([r_h * np.cos(az), r_h * np.sin(az), np.full(5, z)])
    lower = np.column_stack([r_h * np.cos(az + np.pi / 5), r_h * np.sin(az + np.pi / 5),
                             np.full(5, -z)])
    return np.vstack([[[0.0, 0.0, SQRT3]], upper, lower, [[0.0, 0.0, -SQRT3]]])


def _dodecahedron() -> np.ndarray:
    a, b = 1.0 / PHI, PHI
    rest = []
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            rest.append([0.0, s1 * a, s2 * b])
            rest.append([s1 * a, s2 * b, 0.0])
            rest.append([s1 * b, 0.0, s2 * a])
    return np.vstack([_cube(), np.array(rest)])


def _tilted(name: str) -> np.ndarray:
    base, yaw, tilt = TILTS[name]
    c, s = np.cos(np.deg2rad(yaw)), np.sin(np.deg2rad(yaw))
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    c, s = np.cos(np.deg2rad(tilt)), np.sin(np.deg2rad(tilt))
    ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    unit: np.ndarray = _UNIT[base]() @ (ry @ rz).T
    return unit


def _spread(n: int) -> np.ndarray:
    if n == 1:
        return np.array([[0.0, 0.0, SQRT3]])
    k = np.arange(n, dtype=float)
    z = 1.0 - (2.0 * k + 1.0) / n
    r_h = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    az = k * np.pi * (3.0 - np.sqrt(5.0))  # golden angle
    return SQRT3 * np.column_stack([r_h * np.cos(az), r_h * np.sin(az), z])


_UNIT = {
    "tetrahedron": _tetrahedron,
    "octahedron": _octahedron,
    "cube": _cube,
    "icosahedron": _icosahedron,
    "dodecahedron": _dodecahedron,
}


def resolve_shape(shape: str, n: int) -> str:
    """The concrete shape for ``n`` hunters (``auto`` resolved); raise ValueError if invalid."""
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"formation needs at least one hunter, got n={n!r}")
    if shape not in SHAPES:
        raise ValueError(f"unknown formation shape {shape!r}; expected one of {', '.join(SHAPES)}")
    if shape == "auto":
        return _AUTO_BY_N.get(int(n), "spread")
    if shape != "spread" and PLATONIC_SIZES[shape] != n:
        raise ValueError(
            f"formation shape {shape!r} has {PLATONIC_SIZES[shape]} vertices, "
            f"but {n} hunters were given; use 'auto' or 'spread'"
        )
    return shape


def formation_offsets(shape: str, n: int, size: float = 1.0) -> np.ndarray:
    """Offsets (n, 3) of the formation vertices from the target, ENU metres.

    ``size`` is the paper's ``l``; every vertex lies at ``size * sqrt(3)`` from
    the target. Raises ValueError for an unknown shape, a shape whose vertex
    count differs from ``n``, ``n < 1`` or ``size <= 0``.
    """
    if not np.isfinite(size) or size <= 0.0:
        raise ValueError(f"formation size must be a positive number of metres, got {size!r}")
    name = resolve_shape(shape, n)
    if name == "spread":
        unit = _spread(int(n))
    elif name in TILTS:
        unit = _tilted(name)
    else:
        unit = _UNIT[name]()
    return unit * float(size)


def formation_vertices(target: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Vertex positions (n, 3): the target position (3,) plus the offsets (n, 3)."""
    target = np.asarray(target, dtype=float)
    offsets = np.asarray(offsets, dtype=float)
    if target.shape != (3,) or offsets.ndim != 2 or offsets.shape[1] != 3:
        raise ValueError(f"expected target (3,) and offsets (n, 3), got {target.shape} "
                         f"and {offsets.shape}")
    return target[None, :] + offsets


@dataclass(frozen=True)
class Formation:
    """A formation: shape name (see module doc) and size ``l`` in metres."""

    shape: str = "auto"
    size: float = 1.0

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(
                f"unknown formation shape {self.shape!r}; expected one of {', '.join(SHAPES)}"
            )
        if not np.isfinite(self.size) or self.size <= 0.0:
            raise ValueError(f"formation size must be positive, got {self.size!r}")

    @property
    def radius(self) -> float:
        """Distance of every vertex from the target (m)."""
        return self.size * SQRT3

    def offsets(self, n: int) -> np.ndarray:
        """Vertex offsets (n, 3) for ``n`` hunters."""
        return formation_offsets(self.shape, n, self.size)

    def vertices(self, target: np.ndarray, n: int) -> np.ndarray:
        """Vertex positions (n, 3) around ``target`` for ``n`` hunters."""
        return formation_vertices(target, self.offsets(n))
