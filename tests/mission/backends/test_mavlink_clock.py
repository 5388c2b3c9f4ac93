"""The MAVLink backend runs on the vehicles' clock: the slowest linked vehicle's time
since boot, each vehicle aligned when first seen and again when its link comes back.

The Fleet here is a stand-in with just the state the clock reads (named as such); the
real Fleet is exercised end to end in tests/mission/test_run_e2e.py."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from mission.backends.mavlink import MavlinkBackend


class _NoEvents:
    def get_nowait(self) -> None:
        return None

    def close(self) -> None:
        pass


class StandInFleet:
    def __init__(self, times: dict[int, float]) -> None:
        self.states = {
            s: SimpleNamespace(connected=True, vehicle_time_s=t) for s, t in times.items()
        }

    def events(self) -> _NoEvents:
        return _NoEvents()

    def set(self, sysid: int, t: float | None = None, connected: bool = True) -> None:
        st = self.states[sysid]
        st.connected = connected
        if t is not None:
            st.vehicle_time_s = t


@pytest.fixture
async def setup():
    fleet = StandInFleet({1: 100.0, 2: 40.0})  # booted at different times
    backend = MavlinkBackend(
        fleet, picture=None, truth=None, speed_factor=1.0, sysids=(1, 2)  # type: ignore[arg-type]
    )
    return fleet, backend


async def test_vehicles_booted_at_different_times_share_one_clock_from_zero(setup):
    fleet, backend = setup
    assert backend.now() == 0.0
    fleet.set(1, 101.0)
    fleet.set(2, 40.5)
    assert backend.now() == pytest.approx(0.5)  # the slowest vehicle sets the pace


async def test_a_lost_vehicle_stops_holding_the_clock_back_and_is_realigned_on_return(setup):
    fleet, backend = setup
    backend.now()
    fleet.set(1, 102.0)
    fleet.set(2, 40.5, connected=False)  # frozen: its link is lost
    assert backend.now() == pytest.approx(2.0)
    fleet.set(1, 103.0)
    fleet.set(2, 400.0, connected=True)  # back, with a time that has nothing to do with ours
    assert backend.now() == pytest.approx(3.0)  # realigned, not 360 s ahead
    fleet.set(1, 104.0)
    fleet.set(2, 400.5)
    assert backend.now() == pytest.approx(3.5)  # now vehicle 2 is the slowest


async def test_the_clock_never_goes_back(setup):
    fleet, backend = setup
    backend.now()
    fleet.set(1, 105.0)
    fleet.set(2, 45.0)
    assert backend.now() == pytest.approx(5.0)
    fleet.set(1, 104.0)  # a stale frame from vehicle 1
    assert backend.now() == pytest.approx(5.0)


async def test_without_any_linked_vehicle_the_clock_stands_still(setup):
    fleet, backend = setup
    fleet.set(1, 101.0)
    fleet.set(2, 41.0)
    t = backend.now()
    fleet.set(1, connected=False)
    fleet.set(2, connected=False)
    assert backend.now() == t
