"""Formation vertices: the paper's tetrahedron, platonic solids, spread, validation."""

import numpy as np
import pytest

from gcs.hunt.formation import (
    PHI,
    Formation,
    formation_offsets,
    formation_vertices,
    resolve_shape,
)

SQRT3 = np.sqrt(3.0)
PLATONIC = {"tetrahedron": 4, "octahedron": 6, "cube": 8, "icosahedron": 12, "dodecahedron": 20}
# (edge length at unit size l = 1, vertex degree)
EDGE_DEGREE = {
    "tetrahedron": (2 * np.sqrt(2.0), 3),
    "octahedron": (SQRT3 * np.sqrt(2.0), 4),
    "cube": (2.0, 3),
    "icosahedron": (SQRT3 / np.sin(2 * np.pi / 5), 5),
    "dodecahedron": (2.0 / PHI, 3),
}


def _pairwise(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)


def test_paper_tetrahedron_vertices_in_paper_order():
    target = np.array([0.0, 0.0, 3.0])
    v = formation_vertices(target, formation_offsets("tetrahedron", 4, 1.0))
    expected = [[1, 1, 4], [1, -1, 2], [-1, 1, 2], [-1, -1, 4]]
    np.testing.assert_array_equal(v, np.array(expected, dtype=float))


def test_tetrahedron_scales_with_size():
    v = formation_offsets("tetrahedron", 4, 2.5)
    np.testing.assert_array_equal(v[0], [2.5, 2.5, 2.5])
    np.testing.assert_array_equal(v[3], [-2.5, -2.5, 2.5])


@pytest.mark.parametrize("shape", list(PLATONIC))
@pytest.mark.parametrize("size", [0.5, 1.0, 3.0])
def test_platonic_vertices_distinct_equidistant_and_regular(shape, size):
    n = PLATONIC[shape]
    off = formation_offsets(shape, n, size)
    assert off.shape == (n, 3)
    np.testing.assert_allclose(np.linalg.norm(off, axis=1), size * SQRT3, rtol=1e-12)
    d = _pairwise(off) + np.eye(n) * 1e9
    edge, degree = EDGE_DEGREE[shape]
    assert d.min() == pytest.approx(edge * size, rel=1e-12)  # distinct, right edge
    np.testing.assert_array_equal((np.abs(d - edge * size) < 1e-9 * size).sum(axis=1),
                                  np.full(n, degree))
    np.testing.assert_allclose(off.mean(axis=0), 0.0, atol=1e-12)  # centred on the target


@pytest.mark.parametrize("n", [1, 2, 3, 5, 7, 9, 13, 30])
def test_spread_vertices_distinct_equidistant_and_even(n):
    off = formation_offsets("spread", n, 1.0)
    assert off.shape == (n, 3)
    np.testing.assert_allclose(np.linalg.norm(off, axis=1), SQRT3, rtol=1e-12)
    if n > 1:
        d_min = (_pairwise(off) + np.eye(n) * 1e9).min()
        # Fibonacci points: nearest neighbour ~3/sqrt(n) on the unit sphere
        assert d_min >= 2.5 / np.sqrt(n) * SQRT3


def test_single_hunter_is_above_the_target():
    np.testing.assert_allclose(formation_offsets("auto", 1, 2.0), [[0.0, 0.0, 2.0 * SQRT3]])


@pytest.mark.parametrize("n,expected", [(4, "tetrahedron"), (6, "octahedron"), (8, "cube"),
                                        (12, "icosahedron"), (20, "dodecahedron"),
                                        (1, "spread"), (5, "spread"), (7, "spread")])
def test_auto_picks_platonic_solid_else_spread(n, expected):
    assert resolve_shape("auto", n) == expected
    np.testing.assert_array_equal(formation_offsets("auto", n), formation_offsets(expected, n))


def test_octahedron_has_no_vertex_above_another():
    off = formation_offsets("octahedron", 6)
    dxy = _pairwise(off[:, :2]) + np.eye(6) * 1e9
    assert dxy.min() == pytest.approx(SQRT3 * np.sqrt(2.0 / 3.0) * 2 * np.sin(np.pi / 6))


def test_cube_contains_paper_tetrahedron_first():
    np.testing.assert_array_equal(formation_offsets("cube", 8)[:4],
                                  formation_offsets("tetrahedron", 4))


@pytest.mark.parametrize("shape,n", [("cube", 5), ("tetrahedron", 3), ("dodecahedron", 12)])
def test_wrong_vertex_count_raises(shape, n):
    with pytest.raises(ValueError, match=f"'{shape}' has {PLATONIC[shape]} vertices"):
        formation_offsets(shape, n)


@pytest.mark.parametrize("size", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_size_raises(size):
    with pytest.raises(ValueError, match="size"):
        formation_offsets("auto", 4, size)
    with pytest.raises(ValueError, match="size"):
        Formation("auto", size)


def test_unknown_shape_and_no_hunters_raise():
    with pytest.raises(ValueError, match="unknown formation shape 'pyramid'"):
        formation_offsets("pyramid", 4)
    with pytest.raises(ValueError, match="unknown formation shape"):
        Formation("pyramid")
    with pytest.raises(ValueError, match="at least one hunter"):
        formation_offsets("auto", 0)


def test_formation_value():
    f = Formation("auto", 1.0)
    assert f == Formation()
    assert f.radius == pytest.approx(SQRT3)
    v = f.vertices(np.array([1.0, 2.0, 3.0]), 4)
    np.testing.assert_array_equal(v[1], [2.0, 1.0, 2.0])
    with pytest.raises(AttributeError):
        f.size = 2.0  # type: ignore[misc]


def test_formation_vertices_validates_shapes():
    with pytest.raises(ValueError, match="target"):
        formation_vertices(np.zeros(2), np.zeros((4, 3)))
