"""Helpers for tests that drive `uav-hunt run` as a real process and watch its children."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from tests.conftest import ROOT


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


def report(tmp_path: Path) -> dict[str, Any]:
    """The run's report.json."""
    return json.loads((tmp_path / "out" / "report.json").read_text())


def vehicle_log(tmp_path: Path, instance: int) -> str:
    return (tmp_path / "out" / "logs" / f"vehicle{instance}.log").read_text(errors="replace")
