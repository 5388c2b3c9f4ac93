"""The simulation halves on their own: `uav-hunt world SCENARIO` serves a foreign zenoh
client the scenario's target and obstacles; `uav-hunt vehicles SCENARIO` keeps the
scenario's vehicles up for `uav-hunt run --external` to fly from another terminal."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import threading

import pytest
import zenoh

from protocol.zenoh_session import free_tcp_port
from tests.conftest import ROOT

pytestmark = pytest.mark.timeout(180)


def test_world_serves_a_foreign_zenoh_client_the_circling_target(processes):
    port = free_tcp_port()
    world = processes.start(
        "-m", "mission", "world", "fig7", "--arena", "foreign",
        "--zenoh-listen", f"tcp/127.0.0.1:{port}",
    )
    # A plain zenoh client, nothing of ours: connect to that port, subscribe, read JSON.
    config = zenoh.Config.from_json5(json.dumps({
        "mode": "client",
        "connect": {"endpoints": [f"tcp/127.0.0.1:{port}"]},
        "scouting": {"multicast": {"enabled": False}},
    }))
    samples: list[dict] = []
    got = threading.Event()

    def on_target(sample: zenoh.Sample) -> None:
        samples.append(json.loads(sample.payload.to_bytes()))
        if len(samples) >= 40:
            got.set()

    session = None
    for _ in range(50):  # the world may still be opening its listener
        try:
            session = zenoh.open(config)
            break
        except zenoh.ZError:
            assert world.poll() is None, processes.log(world)
            threading.Event().wait(0.1)
    assert session is not None
    try:
        session.declare_subscriber("hunt/foreign/target/**", on_target)
        assert got.wait(20.0), processes.log(world)
    finally:
        session.close()
    # Fig. 7: a circle of radius 4 m around (0, 0, 8) at 0.1 m/s.
    for s in samples:
        x, y, z = s["position"]
        assert math.hypot(x, y) == pytest.approx(4.0, abs=0.01)
        assert z == pytest.approx(8.0, abs=1e-6)
        assert math.hypot(*s["velocity"][:2]) == pytest.approx(0.1, abs=1e-3)
    world.send_signal(signal.SIGINT)
    assert world.wait(timeout=10) == 0


def test_vehicles_stay_up_for_an_external_run_then_stop_on_ctrl_c(tmp_path):
    vehicles = subprocess.Popen(
        [sys.executable, "-m", "mission", "vehicles", "fig5", "--out", str(tmp_path / "v")],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        banner = vehicles.stderr.readline()
        assert banner.startswith("4 vehicles of fig5"), banner
        run = subprocess.run(
            [sys.executable, "-m", "mission", "run", "fig5", "--external",
             "--out", str(tmp_path / "run"), "--no-plots", "--json"],
            cwd=ROOT, capture_output=True, text=True, timeout=120,
        )
        assert run.returncode == 0, run.stderr
        report = json.loads(run.stdout)
        assert report["captured"] and report["mode"] == "external"
        assert vehicles.poll() is None  # still up after the run landed them
        vehicles.send_signal(signal.SIGINT)
        _, err = vehicles.communicate(timeout=20)
    finally:
        vehicles.kill()
    assert vehicles.returncode == 0, err
    assert "stopping the vehicles" in err
