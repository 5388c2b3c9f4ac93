"""`uav-hunt run` leaves no process and no port behind: Ctrl-C, a child's crash, a failed start."""

from __future__ import annotations

import signal
import socket

import pytest

from tests.mission.run_helpers import ours, ports_free, start_run, wait_hunting

pytestmark = pytest.mark.timeout(120)


def test_ctrl_c_stops_every_process(tmp_path):
    arena = "teardown-sigint"
    proc = start_run(tmp_path, arena)
    try:
        wait_hunting(tmp_path, proc)
        assert len(ours(arena)) == 5  # world + 4 vehicles
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert ours(arena) == []
    assert ports_free()


def test_failed_start_busy_port_names_it(tmp_path):
    arena = "teardown-busy"
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", 14582))  # vehicle 2's offboard port
    try:
        proc = start_run(tmp_path, arena)
        _, err = proc.communicate(timeout=60)
    finally:
        blocker.close()
    assert proc.returncode == 2, err
    assert "14582" in err and "in use" in err and "Traceback" not in err
    assert ours(arena) == []
    assert ports_free()
