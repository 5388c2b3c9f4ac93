"""Chaos: faults in a real SITL run (processes, UDP, zenoh on loopback) degrade the hunt,
never end it unsafely. Each test asserts the outcome, the report, the exit code, that the
healthy vehicles landed and disarmed, and that no process is left behind."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from tests.mission.run_helpers import (
    HUNT_LIMIT_S,
    ours,
    ports_free,
    report,
    start_run,
    vehicle_log,
    wait_hunting,
    wait_logged,
)

pytestmark = pytest.mark.timeout(150)


def _vehicle_pid(arena: str, instance: int) -> int:
    return next(
        p
        for p in ours(arena)
        if f"--instance\x00{instance}\x00".encode() in Path(f"/proc/{p}/cmdline").read_bytes()
    )


def _world_pid(arena: str) -> int:
    return next(
        p
        for p in ours(arena)
        if b"world_emulator.process" in Path(f"/proc/{p}/cmdline").read_bytes()
    )


def _landed(tmp_path: Path, instance: int) -> bool:
    return "Disarmed by auto disarm" in vehicle_log(tmp_path, instance)


def test_a_vehicle_killed_mid_hunt_degrades_the_hunt(tmp_path):
    arena = "chaos-kill"
    proc = start_run(tmp_path, arena)
    try:
        wait_hunting(tmp_path, proc)
        os.kill(_vehicle_pid(arena, 1), signal.SIGKILL)  # sysid 2
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert "Traceback" not in err
    r = report(tmp_path)
    # The three others went on hunting: capture counts the hunters still flying.
    assert r["outcome"] == "captured", (r["outcome"], err)
    assert proc.returncode == 0
    kinds = {(f["what"], f["sysid"]) for f in r["faults"]}
    assert ("vehicle_exited", 2) in kinds and ("link_lost", 2) in kinds
    exited = next(f for f in r["faults"] if f["what"] == "vehicle_exited")
    lost = next(f for f in r["faults"] if f["what"] == "link_lost")
    assert lost["t"] - exited["t"] < 3.5  # reported lost within 3.5 s
    for instance in (0, 2, 3):
        assert _landed(tmp_path, instance), vehicle_log(tmp_path, instance)[-500:]
    assert ours(arena) == []
    assert ports_free()


def test_a_frozen_vehicle_does_not_stop_the_others_landing(tmp_path):
    """A vehicle that stops answering (SIGSTOP, a radio gone quiet) until the end: the
    final landing skips it, the healthy three land and disarm, the report says why."""
    arena = "chaos-freeze"
    proc = start_run(tmp_path, arena)
    victim = None
    try:
        wait_hunting(tmp_path, proc)
        victim = _vehicle_pid(arena, 3)  # sysid 4
        os.kill(victim, signal.SIGSTOP)
        _, err = proc.communicate(timeout=120)
    finally:
        if victim is not None:
            try:
                os.kill(victim, signal.SIGCONT)
            except ProcessLookupError:
                pass
        proc.kill()
    assert "Traceback" not in err
    r = report(tmp_path)
    assert r["outcome"] == "captured" and proc.returncode == 0, err
    assert ("link_lost", 4) in {(f["what"], f["sysid"]) for f in r["faults"]}
    for instance in (0, 1, 2):
        assert _landed(tmp_path, instance)
    assert ours(arena) == []
    assert ports_free()


def test_the_world_killed_mid_hunt_holds_the_hunters_and_counts_the_time(tmp_path):
    arena = "chaos-world"
    proc = start_run(tmp_path, arena)
    try:
        wait_hunting(tmp_path, proc)
        os.kill(_world_pid(arena), signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert "Traceback" not in err, err
    r = report(tmp_path)
    kinds = [f["what"] for f in r["faults"]]
    assert "world_exited" in kinds and "picture_lost" in kinds
    # Killed before the hunt began: the whole hunt (its time limit) flew without a picture,
    # and the hunters held instead of chasing a stale target: nobody reached a vertex.
    assert r["outcome"] == "not_captured" and proc.returncode == 1
    assert r["picture_lost_s"] == pytest.approx(HUNT_LIMIT_S, abs=1.0)
    assert r["total_path_length_m"] < 1.0
    for instance in range(4):
        assert _landed(tmp_path, instance)
    assert ours(arena) == []
    assert ports_free()


@pytest.mark.parametrize(
    "phase, marker, outcome",
    [
        ("takeoff", "Mode: Takeoff", "aborted"),
        ("approach", "Mode: Offboard", "aborted"),
        ("landing", "Mode: Land", "captured"),
    ],
)
def test_ctrl_c_in_each_phase_writes_the_report_of_what_was_flown(
    tmp_path, phase, marker, outcome
):
    arena = f"chaos-sigint-{phase}"
    proc = start_run(tmp_path, arena, scenario="fig5" if phase == "landing" else "fig7")
    try:
        wait_logged(tmp_path, proc, marker, count=1)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    r = report(tmp_path)
    assert r["outcome"] == outcome
    assert [f["what"] for f in r["faults"]] == ["interrupted"]
    assert (tmp_path / "out" / "trajectories.csv").exists()
    assert ours(arena) == []
    assert ports_free()


async def test_a_rogue_zenoh_target_publisher_does_not_steer_the_hunt(tmp_path):
    """A peer on the run's router publishes the target's key, 6 m off, at 50 Hz, from
    before the hunt to its end (and one put under an id that sorts first, then silence).
    The hunters capture the real target."""
    import asyncio
    import threading

    from mission import api
    from mission.scenario import find_scenario, load_scenario, scenario_from_dict
    from protocol import keys
    from protocol.payloads import TargetSample, encode
    from protocol.zenoh_session import open_session

    d = load_scenario(find_scenario("fig5")).to_dict()
    d["arena"]["name"] = "chaos-rogue"
    scenario = scenario_from_dict(d, "fig5-rogue")
    real = tuple(float(c) for c in d["target"]["position"])
    stop = threading.Event()

    def rogue(endpoint: str) -> None:
        session = open_session(connect=[endpoint])
        try:
            once = TargetSample(0.0, "00", (9.0, 9.0, 9.0))  # sorts first, then goes silent
            session.put(keys.target_key("chaos-rogue", "00"), encode(once))
            t = 0.0
            while not stop.is_set():
                t += 0.02
                fake = TargetSample(1e6 + t, "0", (real[0] + 6.0, real[1], real[2]))
                session.put(keys.target_key("chaos-rogue", "0"), encode(fake))
                stop.wait(0.02)
        finally:
            session.close()

    async with api.connect(scenario, mode="sitl", out_dir=tmp_path, plots=False) as m:
        endpoint = m.backend.launcher.endpoint  # type: ignore[attr-defined]
        thread = threading.Thread(target=rogue, args=(endpoint,), daemon=True)
        thread.start()
        try:
            await m.takeoff()
            await m.fly_to_starts()
            captured = await m.hunt()
            await m.land()
        finally:
            stop.set()
            await asyncio.to_thread(thread.join, 5.0)
        dropped = m.backend.picture_feed.state.implausible  # type: ignore[attr-defined]
    assert captured and m.report is not None and m.report["outcome"] == "captured"
    assert dropped > 50  # the rogue samples were heard and refused
    # The hunters encircled the real target, not the rogue one 6 m away.
    vertex_errors = [v["final_vertex_error_m"] for v in m.report["vehicles"]]
    assert max(vertex_errors) < 0.3


def test_a_second_run_on_the_same_host_says_what_is_taken(tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    first.mkdir()
    second.mkdir()
    proc = start_run(first, "chaos-first")
    try:
        wait_hunting(first, proc)
        other = start_run(second, "chaos-second")
        _, err2 = other.communicate(timeout=60)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert other.returncode == 2, err2
    lines = [ln for ln in err2.splitlines() if ln.startswith("uav-hunt: error:")]
    assert len(lines) == 1 and "in use" in lines[0] and "Traceback" not in err2
    assert proc.returncode == 0, err  # the first run was not disturbed
    assert report(first)["outcome"] == "captured"
    assert ours("chaos-first") == [] and ours("chaos-second") == []


def test_a_frozen_world_holds_the_hunt_which_resumes_when_it_is_back(tmp_path):
    """SIGSTOP the world (a perception system gone quiet) for a while, then SIGCONT: the
    hunters hold while the picture is stale, and hunt on and capture once it is back."""
    import threading

    arena = "chaos-world-freeze"
    proc = start_run(tmp_path, arena)  # Fig. 7: a 30 s hunt of a circling target
    world = None
    try:
        wait_hunting(tmp_path, proc)
        world = _world_pid(arena)
        os.kill(world, signal.SIGSTOP)
        threading.Event().wait(3.0)  # the outage itself: 3 s of wall time (12 s simulated)
        os.kill(world, signal.SIGCONT)
        _, err = proc.communicate(timeout=120)
    finally:
        if world is not None:
            try:
                os.kill(world, signal.SIGCONT)
            except ProcessLookupError:
                pass
        proc.kill()
    assert "Traceback" not in err, err
    r = report(tmp_path)
    kinds = [f["what"] for f in r["faults"]]
    assert "picture_lost" in kinds and "picture_back" in kinds
    assert kinds.index("picture_lost") < kinds.index("picture_back")
    assert r["outcome"] == "captured" and proc.returncode == 0
    assert 5.0 < r["picture_lost_s"] < 20.0
    assert ours(arena) == []
