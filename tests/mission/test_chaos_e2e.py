"""Chaos: faults in a real SITL run (processes, UDP, zenoh on loopback) degrade the hunt,
never end it unsafely. Each test asserts the outcome, the report, the exit code, that the
healthy vehicles landed and disarmed, and that no process is left behind."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from tests.mission.run_helpers import (
    ours,
    ports_free,
    report,
    start_run,
    vehicle_log,
    wait_hunting,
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
    # Killed before the hunt began: the whole hunt (60 s) flew without a picture, and the
    # hunters held instead of chasing a stale target: nobody reached a vertex.
    assert r["outcome"] == "not_captured" and proc.returncode == 1
    assert r["picture_lost_s"] == pytest.approx(60.0, abs=1.0)
    assert r["total_path_length_m"] < 1.0
    for instance in range(4):
        assert _landed(tmp_path, instance)
    assert ours(arena) == []
    assert ports_free()


def test_ctrl_c_mid_hunt_writes_the_report_of_what_was_flown(tmp_path):
    arena = "chaos-sigint"
    proc = start_run(tmp_path, arena)
    try:
        wait_hunting(tmp_path, proc)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    r = report(tmp_path)
    assert r["outcome"] == "aborted"
    assert [f["what"] for f in r["faults"]] == ["interrupted"]
    assert (tmp_path / "out" / "trajectories.csv").stat().st_size > 100
    assert ours(arena) == []
    assert ports_free()
