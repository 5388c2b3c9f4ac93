"""`uav-hunt run` leaves no process and no port behind: Ctrl-C, a child's crash, a failed start."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.timeout(120)


def scenario_file(tmp_path: Path, arena: str) -> Path:
    """Fig. 7 (a long hunt) in an arena of its own, so its processes can be told apart."""
    src = (ROOT / "mission" / "scenario" / "shipped" / "fig7.toml").read_text()
    path = tmp_path / f"{arena}.toml"
    path.write_text(src.replace('name = "fig7"', f'name = "{arena}"', 2))
    return path


def ours(arena: str) -> list[int]:
    """PIDs of live processes of this run (their command lines name its arena)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().split(b"\0")
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        ours = b"world_emulator.process" in cmd or b"vehicle_emulator" in cmd
        if state != "Z" and ours and arena.encode() in cmd:
            pids.append(int(entry.name))
    return pids


def start_run(tmp_path: Path, arena: str) -> subprocess.Popen:
    out = tmp_path / "out"
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mission",
            "run",
            str(scenario_file(tmp_path, arena)),
            "--out",
            str(out),
            "--no-plots",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_hunting(tmp_path: Path, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until every vehicle has switched to offboard (the log says so)."""
    logs = tmp_path / "out" / "logs"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read()
        texts = [p.read_text(errors="replace") for p in logs.glob("vehicle*.log")]
        if len(texts) == 4 and all("Mode: Offboard" in t for t in texts):
            return
        time.sleep(0.1)
    raise TimeoutError("the run never reached the hunt")


def ports_free() -> bool:
    for port in (14580, 14581, 14582, 14583, 18570, 18571, 18572, 18573):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
        finally:
            s.close()
    return True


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


def test_child_crash_ends_the_run_cleanly(tmp_path):
    arena = "teardown-crash"
    proc = start_run(tmp_path, arena)
    try:
        wait_hunting(tmp_path, proc)
        victim = next(
            p
            for p in ours(arena)
            if b"--instance\x001\x00" in Path(f"/proc/{p}/cmdline").read_bytes()
        )
        os.kill(victim, signal.SIGKILL)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 3, err  # ended by a fault, not a user error
    assert "vehicle1 exited" in err and "Traceback" not in err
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
