"""Strategy value types: validation, immutability, defaults."""

import numpy as np
import pytest

from gcs.hunt.strategy import HunterState, Setpoint, TargetState


def test_values_are_float_vectors_and_read_only():
    h = HunterState(3, [1, 2, 3])
    assert h.position.dtype == float
    np.testing.assert_array_equal(h.velocity, 0.0)
    assert h.in_air
    with pytest.raises(ValueError):
        h.position[0] = 5.0
    with pytest.raises(AttributeError):
        h.sysid = 4  # type: ignore[misc]


def test_inputs_are_copied():
    p = np.array([1.0, 2.0, 3.0])
    t = TargetState(p)
    p[0] = 9.0
    assert t.position[0] == 1.0


@pytest.mark.parametrize("bad", [[1, 2], [1, 2, 3, 4], [1, np.nan, 3], [[1, 2, 3], [4, 5, 6]]])
def test_bad_vectors_raise(bad):
    with pytest.raises(ValueError, match="3 finite numbers"):
        Setpoint(1, bad)


def test_setpoint_defaults():
    sp = Setpoint(2, [0, 0, 1])
    np.testing.assert_array_equal(sp.velocity, 0.0)
    np.testing.assert_array_equal(sp.acceleration, 0.0)
    assert sp.yaw is None
