"""The picture does not take every sample it hears: a target sample that is not newer
than the last one (stale, replayed) or that jumps farther than the target can travel is
dropped, a dead entry never hides a live one, and the ground station follows the id it
was told to follow."""

from __future__ import annotations

import pytest

from gcs.picture import JUMP_TOLERANCE_M, PictureState
from protocol.payloads import TargetSample, encode


def _put(state: PictureState, t: float, pos, ident: str = "0", vel=(0.0, 0.0, 0.0)) -> bool:
    return state.ingest(f"hunt/lab/target/{ident}", encode(TargetSample(t, ident, pos, vel)))


@pytest.fixture
def clock():
    return [100.0]


@pytest.fixture
def state(clock):
    return PictureState("lab", clock=lambda: clock[0], max_target_speed=1.0)


def test_a_sample_within_the_targets_reach_is_taken(state, clock):
    assert _put(state, 1.0, (0, 0, 5), vel=(1.0, 0, 0))
    clock[0] += 0.05
    # 1 m/s for 0.05 s predicts x = 0.05; 0.3 m further is within the tolerance.
    assert _put(state, 1.05, (0.35, 0, 5))
    assert state.snapshot().target("0").position == (0.35, 0, 5)


def test_a_jump_beyond_the_targets_speed_is_dropped(state, clock):
    """A rogue publisher 6 m away under the real target's id is not believed."""
    assert _put(state, 1.0, (0, 0, 5))
    clock[0] += 0.05
    assert not _put(state, 1.05, (6, 0, 5))
    assert state.implausible == 1
    assert state.snapshot().target("0").position == (0, 0, 5)
    # Exactly at the edge of the reach: max speed x dt + tolerance.
    clock[0] += 0.05
    edge = 1.0 * 0.1 + JUMP_TOLERANCE_M - 1e-6
    assert _put(state, 1.1, (edge, 0, 5))


def test_a_replayed_or_older_sample_is_dropped(state, clock):
    assert _put(state, 2.0, (0, 0, 5))
    clock[0] += 0.05
    assert not _put(state, 2.0, (0, 0, 5))  # the same sample again
    assert not _put(state, 1.5, (0, 0, 5))  # an old one
    assert state.implausible == 2


def test_a_stale_entry_gives_way_to_any_fresh_sample(state, clock):
    """A world restarted (its clock back at 0, the target elsewhere) is followed again."""
    assert _put(state, 30.0, (0, 0, 5))
    clock[0] += 1.0  # stale after 0.5 s
    assert state.snapshot().is_stale
    assert _put(state, 0.1, (8, 8, 5))
    assert not state.snapshot().is_stale


def test_without_an_id_the_freshest_target_is_followed(clock):
    """One put of a target that then went silent must not block the live one, whatever
    its id sorts as."""
    state = PictureState("lab", clock=lambda: clock[0])
    assert _put(state, 1.0, (6, 0, 5), ident="00rogue")
    clock[0] += 0.3
    assert _put(state, 1.3, (0, 0, 5), ident="target")
    assert state.snapshot().target().id == "target"
    assert state.snapshot().target("00rogue").id == "00rogue"  # asked for by name: that one


def test_forget_target_takes_the_next_sample_whatever_it_says(state, clock):
    """After the ground station itself moved the simulated target."""
    assert _put(state, 1.0, (0, 0, 5))
    state.forget_target("0")
    clock[0] += 0.05
    assert _put(state, 1.05, (4, 4, 5))
