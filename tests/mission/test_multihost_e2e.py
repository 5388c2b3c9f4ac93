"""Vehicles and world on one "host", the GCS on another: one machine, two loopback
addresses (Linux routes all of 127.0.0.0/8 to lo) and two zenoh routers linked to each
other. The vehicles (127.0.0.2) connect to the router hosted with them, the world is a
client of that router, the GCS (127.0.0.3) hosts its own router linked to it, listens
for the vehicles' MAVLink on its own address, and captures Fig. 5: MAVLink crosses
between the addresses, the picture and the truth between the routers (zenoh routes
them; nothing of ours relays)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from protocol.zenoh_session import free_tcp_port
from tests.conftest import ROOT

pytestmark = pytest.mark.timeout(240)

VEHICLE_HOST = "127.0.0.2"
GCS_HOST = "127.0.0.3"


def _start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "mission", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return err


def test_vehicles_and_world_on_one_host_gcs_on_another_capture_fig5(tmp_path):
    router_a = f"tcp/{VEHICLE_HOST}:{free_tcp_port(VEHICLE_HOST)}"
    vehicles = _start("vehicles", "fig5", "--out", str(tmp_path / "v"),
                      "--bind", VEHICLE_HOST, "--gcs-host", GCS_HOST,
                      "--zenoh-listen", router_a)
    world = None
    try:
        banner = vehicles.stderr.readline()  # printed once the router and vehicles are up
        assert banner.startswith("4 vehicles of fig5"), banner + _stop(vehicles)
        lines = [vehicles.stderr.readline() for _ in range(5)]
        assert f"UDP {VEHICLE_HOST}:14580..14583 -> {GCS_HOST}:14540..14543" in lines[0]
        assert f"zenoh router: {router_a}" in lines[2]
        world = _start("world", "fig5", "--zenoh-connect", router_a)
        run = subprocess.run(
            [sys.executable, "-m", "mission", "run", "fig5", "--external", "--no-world",
             "--listen-host", GCS_HOST, "--zenoh-connect", router_a,
             "--out", str(tmp_path / "run"), "--no-plots", "--json"],
            cwd=ROOT, capture_output=True, text=True, timeout=180,
        )
        assert run.returncode == 0, run.stderr
        report = json.loads(run.stdout)
        assert report["captured"] and report["mode"] == "external"
        assert report["collisions"] == 0  # the vehicles' truth crossed the routers too
        assert report["capture_time_s"] < 10.0
        assert report["picture_lost_s"] == 0.0
        assert vehicles.poll() is None and world.poll() is None
    finally:
        err_w = _stop(world) if world is not None else ""
        err_v = _stop(vehicles)
    assert vehicles.returncode == 0, err_v
    assert world is not None and world.returncode in (0, 130), err_w
