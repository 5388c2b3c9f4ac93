"""Scripted missions: the machinery of `uav-hunt run`, one phase at a time.

    import asyncio
    from mission import api

    async def main():
        async with api.connect("fig5", mode="inprocess", out_dir="runs/scripted") as m:
            await m.takeoff()
            await m.fly_to_starts()
            captured = await m.hunt()
            await m.land()
        print(captured, m.report["total_path_length_m"])

    asyncio.run(main())

``mode`` is "sitl" (vehicle processes, the default), "inprocess" or "external"
(vehicles already running; ``connections`` as for the Fleet). Leaving the block
stops every process; after a hunt, the report, trajectories and plots are
written to ``out_dir`` and ``m.report`` holds the report. The speed policy of
``uav-hunt run`` applies (attitude control over MAVLink is capped at speed 2
unless ``speed`` is given); ``m.warning`` says when it did.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from gcs.hunt.controller import ControlMode
from gcs.hunt.strategy import HunterState, Strategy
from mission.backends.contract import RUN_MODES, Backend, RunMode
from mission.errors import UserError
from mission.hunt import TAKEOFF_ALTITUDE_M, HuntMission, Progress
from mission.run import RunOptions, open_backend, speed_policy, truth_summary, write_outputs
from mission.scenario import Scenario, find_scenario, load_scenario


class MissionSession:
    """A scenario's backend, opened for a script: its phases one call at a time."""

    def __init__(
        self,
        scenario: Scenario,
        options: RunOptions,
        on_progress: Callable[[Progress], None] | None,
        strategy: Strategy | None,
    ) -> None:
        self.scenario = scenario
        self.options = options
        self._on_progress = on_progress
        self._strategy = strategy
        self._backend: Backend | None = None
        self._mission: HuntMission | None = None
        self.report: dict[str, Any] | None = None
        self.warning: str | None = None

    @property
    def backend(self) -> Backend:
        if self._backend is None:
            raise RuntimeError("use the session inside `async with`")
        return self._backend

    @property
    def mission(self) -> HuntMission:
        if self._mission is None:
            raise RuntimeError("use the session inside `async with`")
        return self._mission

    async def __aenter__(self) -> MissionSession:
        self._backend = await open_backend(self.scenario, self.options)
        self._mission = HuntMission(
            self.scenario,
            self._backend,
            control=self.options.control,
            on_progress=self._on_progress,
            strategy=self._strategy,
        )
        return self

    async def __aexit__(self, *exc: object) -> None:
        backend, mission = self.backend, self.mission
        truth = truth_summary(backend)
        await backend.close()
        if exc[0] is None and mission.hunt_start is not None:
            self.report = write_outputs(
                self.scenario, mission.result(), truth, self.options, mission.control
            )

    @property
    def hunters(self) -> list[HunterState]:
        """The hunters as the GCS sees them now (world ENU)."""
        return self.backend.hunters()

    async def takeoff(self, altitude: float = TAKEOFF_ALTITUDE_M) -> None:
        await self.mission.takeoff(altitude)

    async def fly_to_starts(self) -> None:
        await self.mission.fly_to_starts()

    async def hunt(self) -> bool:
        return await self.mission.hunt()

    async def land(self) -> None:
        await self.mission.land()


def connect(
    scenario: str | Path | Scenario,
    *,
    mode: RunMode = "sitl",
    out_dir: str | Path | None = None,
    control: ControlMode | None = None,
    speed: float | None = None,
    connections: Sequence[str] = (),
    plots: bool = True,
    on_progress: Callable[[Progress], None] | None = None,
    strategy: Strategy | None = None,
) -> MissionSession:
    """A mission session for a scenario (file, shipped name or Scenario); ``async with`` it."""
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(find_scenario(scenario))
    if mode not in RUN_MODES:
        raise UserError(f"mode must be one of {', '.join(RUN_MODES)}, got {mode!r}")
    if speed is not None:
        scenario = scenario.with_overrides(speed_factor=speed)
    scenario, warning = speed_policy(scenario, mode, control, insist=speed is not None)
    out = Path(out_dir) if out_dir is not None else Path("runs") / scenario.name
    options = RunOptions(
        out_dir=out,
        mode=mode,
        control=control,
        plots=plots,
        progress=False,
        external_connections=tuple(connections),
    )
    session = MissionSession(scenario, options, on_progress, strategy)
    session.warning = warning
    return session


__all__ = ["MissionSession", "connect"]
