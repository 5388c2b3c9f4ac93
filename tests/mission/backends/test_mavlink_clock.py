"""The MAVLink backend runs on the vehicles' clock: the slowest linked vehicle's time
since boot, each vehicle aligned when first seen and again when its link comes back.

The Fleet here is a stand-in with just the state the clock reads (named as such); the
real Fleet is exercised end to end in tests/mission/test_run_e2e.py."""

from __future__ import annotations

import asyncio
import math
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

    @property
    def clocks(self) -> dict[int, tuple[bool, float | None, float]]:
        # (connected, time since boot, the loop time it came: unused where nothing advances)
        return {s: (st.connected, st.vehicle_time_s, 0.0) for s, st in self.states.items()}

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


def _pace(backend, seconds_wall: float, held_speed: float, step_s: float = 0.5) -> None:
    """Feed the pace watch ``seconds_wall`` of wall time at ``held_speed`` x."""
    wall = backend._pace_wall
    for _ in range(int(round(seconds_wall / step_s))):
        wall += step_s
        backend._now += held_speed * step_s
        backend._watch_pace(wall)
    backend._pace_wall = wall


@pytest.fixture
async def paced():
    fleet = StandInFleet({1: 0.0})
    backend = MavlinkBackend(
        fleet, picture=None, truth=None, speed_factor=4.0, sysids=(1,)  # type: ignore[arg-type]
    )
    backend._pace_wall = 1000.0
    backend._watch_pace(backend._pace_wall)
    return backend


async def test_vehicles_holding_the_speed_factor_raise_nothing(paced):
    _pace(paced, 20.0, held_speed=3.9)
    assert paced.check() == []


async def test_vehicles_falling_behind_are_reported_once_then_every_tenth_window(paced):
    from mission.backends.mavlink import PACE_WINDOW_S

    _pace(paced, 2 * PACE_WINDOW_S, held_speed=2.5)  # 0.62 of 4x: behind, not stopping
    faults = paced.check()
    assert [f.what for f in faults] == ["clock_behind"]
    assert "hold 2.5x of speed 4x" in faults[0].detail
    _pace(paced, 6 * PACE_WINDOW_S, held_speed=2.5)
    assert paced.check() == []  # said once; again only at the tenth slow window


async def test_far_behind_for_long_stops_the_run(paced):
    from mission.backends.mavlink import PACE_STOP_WINDOWS, PACE_WINDOW_S
    from mission.errors import RunFault

    _pace(paced, (PACE_STOP_WINDOWS - 1) * PACE_WINDOW_S, held_speed=1.0)
    paced.check()  # behind, but not yet for long enough
    _pace(paced, PACE_WINDOW_S, held_speed=1.0)
    with pytest.raises(RunFault, match=r"held only 1\.0x of speed 4x for 10 s"):
        paced.check()


async def test_hunters_are_reported_at_the_hunt_clock_not_at_their_own_samples(setup):
    # vehicle 1's last position was measured 20 ms ahead of the hunt clock (the slowest
    # vehicle, 2), flying east at 4 m/s: the GCS sees it where it was at the clock, 8 cm back
    fleet, backend = setup
    backend.now()
    fleet.set(1, 100.52)
    fleet.set(2, 40.5)
    assert backend.now() == pytest.approx(0.5)
    for sysid, t, x in ((1, 100.52, 10.0), (2, 40.5, 20.0)):
        fleet.states[sysid].__dict__.update(
            position=(x, 0.0, 5.0), velocity=(4.0, 0.0, 0.0), position_time_s=t, in_air=True
        )
    one, two = backend.hunters()
    assert one.position[0] == pytest.approx(10.0 - 4.0 * 0.02)
    assert two.position[0] == pytest.approx(20.0)  # measured at the clock: as it is
    # a sample older than 0.1 s is moved by 0.1 s at most (a quiet link is not dead-reckoned)
    fleet.states[2].position_time_s = 40.0
    assert backend.hunters()[1].position[0] == pytest.approx(20.0 + 4.0 * 0.1)


class TelemetryFleet(StandInFleet):
    """One vehicle flying on the wall clock at K, whose time since boot reaches the GCS in
    20 ms steps (LOCAL_POSITION_NED at 50 Hz): ``next_state`` returns at the next step or
    at its timeout (simulation s), as the real handle does."""

    PERIOD_S = 0.02

    def __init__(self, speed_factor: float) -> None:
        super().__init__({1: 0.0})
        self.k = speed_factor
        self.t0 = asyncio.get_running_loop().time()

    def _sim(self) -> float:
        return (asyncio.get_running_loop().time() - self.t0) * self.k

    @property
    def clocks(self) -> dict[int, tuple[bool, float | None, float]]:
        t = math.floor(self._sim() / self.PERIOD_S + 1e-9) * self.PERIOD_S
        return {1: (True, t, self.t0 + t / self.k)}

    def __getitem__(self, sysid: int) -> TelemetryFleet:
        return self

    async def next_state(self, timeout: float) -> None:
        sim = self._sim()
        step = (math.floor(sim / self.PERIOD_S + 1e-9) + 1) * self.PERIOD_S
        await asyncio.sleep(min(step - sim, timeout) / self.k)


async def test_ticks_come_on_an_absolute_schedule_between_the_telemetry_steps():
    # "dt after this tick's clock" rounded each 50 ms tick up to the next 20 ms frame, 60 ms
    # (a 16.7 Hz hunt); on a schedule of frames alone ticks came 40 and 60 ms apart. Read
    # on the wall clock between frames they come 50 ms apart, 20 of them in 1.0 s.
    fleet = TelemetryFleet(speed_factor=2.0)
    backend = MavlinkBackend(
        fleet, picture=None, truth=None, speed_factor=2.0, sysids=(1,)  # type: ignore[arg-type]
    )
    t0 = backend.now()
    ticks = []
    for _ in range(20):
        await backend.advance(0.05)
        ticks.append(backend.now() - t0)
    assert ticks[-1] == pytest.approx(1.0, abs=0.021)
    gaps = [b - a for a, b in zip([0.0, *ticks], ticks, strict=False)]
    on_time = [g for g in gaps if abs(g - 0.05) <= 0.002]
    assert len(on_time) >= 16, gaps  # a loaded machine may oversleep a frame now and then
    assert max(gaps) <= 0.07 + 1e-6
