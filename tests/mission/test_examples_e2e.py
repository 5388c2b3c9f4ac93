"""The example scripts under examples/ run as a user would run them."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.timeout(180)


def run_example(name: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "examples" / name), *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=170)


def test_scripted_hunt_sitl(tmp_path):
    r = run_example("scripted_hunt.py", "--out", str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "airborne: 1@2.0 m, 2@2.0 m, 3@2.0 m, 4@2.0 m" in r.stdout
    assert "captured" in r.stdout.splitlines()
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["captured"] and report["collisions"] == 0 and report["mode"] == "sitl"


def test_custom_scenario_both_control_modes(tmp_path):
    r = run_example("custom_scenario.py", "--out", str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    for control in ("position", "attitude"):
        report = json.loads((tmp_path / control / "report.json").read_text())
        assert report["captured"] and report["collisions"] == 0
        assert report["mean_tracking_error_m"] < 0.5
        assert report["control"] == control and len(report["vehicles"]) == 6
