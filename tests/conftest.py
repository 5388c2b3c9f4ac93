"""Shared fixtures: real processes on loopback, cleaned up whatever happens."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


class Processes:
    """Starts project processes and guarantees they are gone afterwards.

    Each child's stderr goes to a file in the test's tmp dir (never an unread pipe, which
    would block a chatty child); ``log(p)`` reads it back.
    """

    def __init__(self, log_dir: Path) -> None:
        self.procs: list[subprocess.Popen] = []
        self.log_dir = log_dir
        self.logs: dict[int, Path] = {}

    def start(self, *args: str, **kw) -> subprocess.Popen:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        path = self.log_dir / f"child-{len(self.procs)}.log"
        with open(path, "wb") as err:
            p = subprocess.Popen(
                [sys.executable, *args],
                cwd=ROOT,
                env=env,
                stdout=kw.pop("stdout", subprocess.DEVNULL),
                stderr=kw.pop("stderr", err),
                **kw,
            )
        self.procs.append(p)
        self.logs[p.pid] = path
        return p

    def log(self, p: subprocess.Popen) -> str:
        return self.logs[p.pid].read_text(errors="replace")

    def vehicle(
        self,
        instance: int = 0,
        speed: float = 4.0,
        home: tuple[float, float] | None = None,
        params: dict[str, float] | None = None,
        *extra: str,
    ) -> subprocess.Popen:
        args = ["-m", "vehicle_emulator", "--instance", str(instance), "--speed", str(speed)]
        args += ["--log-level", "INFO"]
        if not any(a.startswith("--zenoh") or a == "--arena" for a in extra):
            args.append("--no-world")
        if home is not None:
            args.append(f"--home={home[0]},{home[1]}")
        for k, v in (params or {}).items():
            args += ["--param", f"{k}={v}"]
        return self.start(*args, *extra)

    def stop_all(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.terminate()
        for p in self.procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)


@pytest.fixture
def processes(tmp_path) -> Iterator[Processes]:
    procs = Processes(tmp_path)
    try:
        yield procs
    finally:
        procs.stop_all()


@pytest.fixture(scope="module")
def zenoh_router() -> Iterator[str]:
    """A router-mode zenoh session on tcp/127.0.0.1 (as the launcher hosts); its endpoint."""
    from protocol.zenoh_session import host_router

    session, endpoint = host_router()
    try:
        yield endpoint
    finally:
        session.close()
