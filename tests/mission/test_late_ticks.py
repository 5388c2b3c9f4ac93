"""A GCS that ticks late (short of CPU: in SITL the vehicles' clock runs on without it) is
counted in the result, the report and the run's summary, not left to be found in the CSV."""

from __future__ import annotations

import asyncio
import gc

import pytest

from mission.backends.inprocess import InProcessBackend
from mission.cli import _summary
from mission.hunt import LATE_TICK_S, HuntMission
from mission.scenario import find_scenario, load_scenario
from vehicle_emulator.dynamics import STEP_S

STALL_S = 0.3  # simulation s the stalled tick lets pass: six 20 Hz position ticks


class StallingBackend(InProcessBackend):
    """In-process, but one advance lets STALL_S pass, as the MAVLink backend's clock does
    when the GCS process got no CPU for STALL_S / speed wall seconds."""

    stall_after: float | None = None
    frozen_at_stall: int | None = None

    async def advance(self, dt: float) -> None:
        if self.stall_after is not None and self.now() >= self.stall_after:
            self.stall_after, dt = None, STALL_S
            self.frozen_at_stall = gc.get_freeze_count()
        await super().advance(dt)


def _fig4(backend_class):
    """A Fig. 4 hunt mission on an in-process backend of ``backend_class``."""
    scenario = load_scenario(find_scenario("fig4"))
    backend = backend_class(
        scenario.world_description(), scenario.vehicles.homes, scenario.vehicles.params
    )
    return HuntMission(scenario, backend), backend


def test_a_stalled_hunt_tick_is_counted_and_reported(tmp_path, capsys):
    mission, backend = _fig4(StallingBackend)

    async def fly():
        await mission.takeoff()
        await mission.fly_to_starts()
        backend.stall_after = backend.now() + 1.0  # mid-hunt
        await mission.hunt()

    asyncio.run(fly())
    result = mission.result()
    assert result.captured
    assert result.late_ticks == 1  # the 20 Hz ticks around it are not late
    assert abs(result.max_tick_gap_s - STALL_S) < 1e-6 and STALL_S > LATE_TICK_S
    # one cause of such stalls, a full pass of the cyclic collector over the whole heap
    # (~90 ms for 135k objects here), is taken off the hunt: what lived before it is frozen
    assert backend.frozen_at_stall is not None and backend.frozen_at_stall > 10_000
    assert gc.get_freeze_count() == 0  # and given back after it

    report = {
        "scenario": "fig4", "captured": True, "capture_time_s": result.capture_time_s,
        "total_path_length_m": 18.0, "lower_bound_m": 17.5, "collisions": 0,
        "min_separation_m": 2.0, "faults": [], "late_ticks": result.late_ticks,
        "max_tick_gap_s": result.max_tick_gap_s,
    }
    _summary(report, tmp_path)
    assert "the GCS ticked late 1 time(s), up to 0.30 s" in capsys.readouterr().out


def test_a_failed_approach_gives_the_frozen_heap_back():
    # a console outlives a run whose approach failed: its heap must not stay frozen
    from mission.errors import VehicleFault

    mission, _ = _fig4(InProcessBackend)

    async def fly():
        await mission.takeoff()
        await mission.fly_to_starts(timeout_s=0.5)  # far too short to get there

    with pytest.raises(VehicleFault, match="did not reach its start point"):
        asyncio.run(fly())
    assert gc.get_freeze_count() == 0


PLAN_S = 0.2  # simulation s the first plan takes (SITL at speed 4: 6-23 ms of wall time)


class FlyOnWhilePlanningBackend(InProcessBackend):
    """A fake of the MAVLink backend's clock, in-process: the models fly on while the GCS
    plans (:meth:`fly_on`), and :meth:`now` shows it only after the next ``advance`` (over
    MAVLink the clock comes with telemetry, read when the GCS yields)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._shown = self._t
        self._flown = 0.0

    def now(self) -> float:
        return self._shown

    def fly_on(self, seconds: float) -> None:
        for _ in range(int(round(seconds / STEP_S))):
            self._step()
        self._flown += seconds

    def flown_while_computing(self, wall_s: float) -> float:
        flown, self._flown = self._flown, 0.0
        return flown

    async def advance(self, dt: float) -> None:
        await super().advance(dt)
        self._shown = self._t


def _hunt(backend_class, plan_s: float = 0.0):
    """A Fig. 4 hunt; each plan takes ``plan_s`` of simulation time (the models fly on)."""
    mission, backend = _fig4(backend_class)
    step = mission.strategy.step

    def planning_step(*args, **kwargs):
        replans = mission.strategy.replans
        out = step(*args, **kwargs)
        if mission.strategy.replans != replans:
            backend.fly_on(plan_s)
        return out

    mission.strategy.step = planning_step

    async def fly():
        await mission.takeoff()
        await mission.fly_to_starts()
        t_asked = backend.now()
        await mission.hunt()
        return t_asked

    t_asked = asyncio.run(fly())
    return mission, t_asked


def test_the_hunt_starts_when_its_first_plan_is_made_and_its_set_points_go_out():
    plain, _ = _hunt(FlyOnWhilePlanningBackend)
    slow, t_asked = _hunt(FlyOnWhilePlanningBackend, PLAN_S)
    # the hunters hovered at their starts while the GCS planned: the hunt's clock starts
    # after, so the first plan's computing is not flown time (in-process it takes none)
    assert slow.hunt_start == pytest.approx(t_asked + PLAN_S)
    assert slow.recording.hunt_start_t == slow.hunt_start
    first = slow.recording.times[slow.recording.hunt_mask()][0]
    assert first == pytest.approx(slow.hunt_start)
    a, b = plain.result(), slow.result()
    # within a tick (the hunters settled 0.2 s longer at their starts), not 0.2 s later
    assert b.captured and abs(b.capture_time_s - a.capture_time_s) <= 0.06
    assert b.late_ticks == 0  # nor is the wait for it a late tick
