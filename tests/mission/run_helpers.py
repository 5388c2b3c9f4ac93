"""Helpers for tests that drive `uav-hunt run` as a real process and watch its children."""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from tests.conftest import ROOT

# The hunt's time limit in these runs (Fig. 7 ships 60 s): a moving target is tracked
# until the limit, and 30 s (7.5 s of wall time at speed 4) leaves a fault injected at the
# hunt's start room to show, at half the wall time of every such test
HUNT_LIMIT_S = 30.0


def scenario_file(tmp_path: Path, arena: str, scenario: str = "fig7") -> Path:
    """A shipped scenario (Fig. 7 by default: a long hunt, limited to :data:`HUNT_LIMIT_S`)
    in an arena of its own, so that its processes can be told apart."""
    src = (ROOT / "mission" / "scenario" / "shipped" / f"{scenario}.toml").read_text()
    src = re.sub(r"(?m)^time_limit_s = .*$", f"time_limit_s = {HUNT_LIMIT_S}", src)
    path = tmp_path / f"{arena}.toml"
    path.write_text(src.replace(f'name = "{scenario}"', f'name = "{arena}"', 2))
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


def start_run(tmp_path: Path, arena: str, scenario: str = "fig7") -> subprocess.Popen:
    out = tmp_path / "out"
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mission",
            "run",
            str(scenario_file(tmp_path, arena, scenario)),
            "--out",
            str(out),
            "--no-plots",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_logged(
    tmp_path: Path, proc: subprocess.Popen, marker: str, timeout: float = 60.0, count: int = 4
) -> None:
    """Until ``count`` vehicle logs hold ``marker`` (a STATUSTEXT the vehicle logs). The
    logs are files the children write: polled, there is no event to await across them."""
    logs = tmp_path / "out" / "logs"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read()
        texts = [p.read_text(errors="replace") for p in logs.glob("vehicle*.log")]
        if sum(marker in t for t in texts) >= count:
            return
        time.sleep(0.1)
    raise TimeoutError(f"the vehicles never logged {marker!r}")


def wait_hunting(tmp_path: Path, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until every vehicle has switched to offboard (the log says so)."""
    wait_logged(tmp_path, proc, "Mode: Offboard", timeout)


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
