"""examples/mavsdk/: scripts written as a MAVSDK user writes them, each run unchanged
against one emulated vehicle process (mavsdk 4.x asyncio API)."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT
from vehicle_emulator.params import SPECS

SPEED = 4.0
pytestmark = pytest.mark.timeout(120)


def run_example(processes, name: str, instance: int, **params) -> subprocess.CompletedProcess:
    """Start vehicle `instance` and run examples/mavsdk/`name` against its offboard link."""
    processes.vehicle(instance, speed=SPEED, params=params)
    url = f"udpin://127.0.0.1:{14540 + instance}"
    return subprocess.run(
        [sys.executable, str(ROOT / "examples" / "mavsdk" / name), url],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=90,
    )


def number(pattern: str, text: str) -> float:
    m = re.search(pattern, text)
    assert m, f"{pattern!r} not in output:\n{text}"
    return float(m.group(1))


def ok(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 0, r.stderr.strip().splitlines()[-1:] or r.stdout
    return r.stdout


def test_takeoff_and_land(processes):
    out = ok(run_example(processes, "takeoff_and_land.py", 21))
    assert number(r"reached (\S+) m", out) == pytest.approx(2.5, abs=0.35)  # MIS_TAKEOFF_ALT
    assert number(r"final altitude (\S+) m", out) == pytest.approx(0.0, abs=0.1)


def test_offboard_position_ned(processes):
    out = ok(run_example(processes, "offboard_position_ned.py", 22))
    assert number(r"at 5 m up, error (\S+) m", out) < 0.2
    assert number(r"at 5 m north, error (\S+) m", out) < 0.2
    assert "landed" in out


def test_offboard_velocity_body(processes):
    out = ok(run_example(processes, "offboard_velocity_body.py", 23))
    assert number(r"ground speed (\S+) m/s", out) == pytest.approx(2.0, abs=0.15)
    assert 90 <= number(r"turned (\S+) deg", out) < 180


def test_offboard_attitude(processes):
    out = ok(run_example(processes, "offboard_attitude.py", 24))
    assert number(r"roll reached (\S+) deg", out) == pytest.approx(15.0, abs=1.0)


def test_telemetry_subscriptions(processes):
    out = ok(run_example(processes, "telemetry.py", 25))
    assert number(r"position \S+ \S+ (\S+) m", out) == pytest.approx(0.0, abs=0.05)
    assert number(r"roll (\S+)", out) == pytest.approx(0.0, abs=1.0)
    assert 90 <= number(r"battery \S+ V (\S+) %", out) <= 100
    assert "flight mode HOLD" in out
    assert "health armable True global position ok True" in out


def test_param_get_set(processes):
    out = ok(run_example(processes, "params.py", 26))
    assert "MPC_XY_CRUISE 5 -> 7.5" in out
    assert "COM_OBL_RC_ACT 0 -> 4" in out
    ints = number(r"(\d+) int and", out)
    floats = number(r"and (\d+) float parameters", out)
    assert ints + floats == len(SPECS)
    assert ints == sum(1 for s in SPECS if s.type == 6)


def test_mission_square_and_return(processes):
    # RTL_RETURN_ALT 60 m (PX4's default) would only make the test slow.
    out = ok(run_example(processes, "mission.py", 27, RTL_RETURN_ALT=5))
    assert "uploaded 4 waypoints" in out
    progress = [int(n) for n in re.findall(r"mission progress (\d+)/4", out)]
    assert progress == sorted(progress) and progress[-1] == 4
    assert "mission finished: 4/4 items" in out
