"""The world's neighbour relay: who is near whom, checked against the vehicles' own models."""

from __future__ import annotations

import numpy as np
import pytest

from protocol.payloads import (
    PayloadError,
    VehicleTruth,
    decode_neighbours,
    encode,
    encode_neighbours,
)
from vehicle_emulator.collision import check_vehicles
from vehicle_emulator.downwash import DEFAULT_PARAMS, downwash_magnitudes
from world_emulator.neighbours import MARGIN_M, in_reach


def test_nobody_is_its_own_neighbour_and_far_vehicles_are_not_near():
    p = np.array([[0.0, 0.0, 3.0], [0.0, 0.0, 3.0], [20.0, 0.0, 3.0]])
    near = in_reach(p)
    assert near.shape == (3, 3)
    assert not near.diagonal().any()
    assert near[0, 1] and near[1, 0]  # same place: contact, both ways
    assert not near[0, 2] and not near[2, 0] and not near[1, 2]


def test_a_vehicle_below_is_not_near_unless_in_contact():
    # j 3 m below i: i's wash acts on j, j's does not act on i (no upward wash)
    p = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 2.0]])
    near = in_reach(p)
    assert near[1, 0] and not near[0, 1]


def test_outside_the_reach_the_downwash_model_is_negligible():
    """Beyond the reach less its margin, the emulator's downwash from a neighbour at three
    times hover thrust is under 3 mN (0.03 % of the weight) at every gap and bearing."""
    rng = np.random.default_rng(7)
    own = np.zeros(3)
    thrust = 3.0 * DEFAULT_PARAMS.reference_thrust_n
    offsets = rng.uniform([-8, -8, -1], [8, 8, 7], size=(5000, 3))
    near = np.array([in_reach(np.vstack([own, d]))[0, 1] for d in offsets])
    # shrink every offset toward the vehicle by the margin: what it may move before the relay
    # is heard again
    shrunk = []
    for d in offsets[~near]:
        h = np.hypot(d[0], d[1])
        scale = max(h - MARGIN_M, 0.0) / h if h > 0 else 0.0
        shrunk.append((d[0] * scale, d[1] * scale, d[2] - np.sign(d[2]) * min(MARGIN_M, abs(d[2]))))
    force = downwash_magnitudes(own, np.asarray(shrunk), np.full(len(shrunk), thrust))
    assert len(shrunk) > 3500
    assert force.max() < 3e-3
    # and inside it the wash is felt: the relay does not drop what matters
    above = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 1.0]])
    assert in_reach(above)[0, 1]
    assert downwash_magnitudes(own, above[1:], [thrust])[0] > 1.0


def test_every_contact_is_within_reach():
    rng = np.random.default_rng(3)
    own = np.zeros(3)
    others = rng.uniform(-1.2, 1.2, size=(2000, 3))
    near = np.array([in_reach(np.vstack([own, d]))[0, 1] for d in others])
    touching = {int(h.id) for h in check_vehicles(own, dict(enumerate(others)), radius=0.5)}
    assert touching and touching <= set(np.flatnonzero(near).tolist())


def test_neighbours_round_trip_and_rogue_relays_are_refused():
    a = VehicleTruth(2.0, 1, (0.0, 0.0, 3.0), thrust_n=9.8, armed=True)
    b = VehicleTruth(2.1, 3, (1.0, 0.0, 3.0))
    t, got = decode_neighbours(encode_neighbours(2.2, 2, [encode(a), encode(b)]), 2)
    assert t == 2.2 and got == (a, b)
    assert decode_neighbours(encode_neighbours(0.0, 2, []), 2) == (0.0, ())
    with pytest.raises(PayloadError, match="expected 2"):
        decode_neighbours(encode_neighbours(2.2, 5, [encode(a)]), 2)
    with pytest.raises(PayloadError, match="this vehicle or repeated"):
        decode_neighbours(encode_neighbours(2.2, 1, [encode(a)]), 1)
    with pytest.raises(PayloadError, match="this vehicle or repeated"):
        decode_neighbours(encode_neighbours(2.2, 2, [encode(a), encode(a)]), 2)
    with pytest.raises(PayloadError, match=r"neighbours\[0\]"):
        decode_neighbours(encode_neighbours(2.2, 2, [b'{"schema": "uav-hunt/vehicle-truth"}']), 2)
    with pytest.raises(PayloadError):
        decode_neighbours(b'{"schema": "uav-hunt/neighbours", "v": 1, "t": 0, "sysid": 2}', 2)
    with pytest.raises(PayloadError):
        encode_neighbours(float("nan"), 2, [])
