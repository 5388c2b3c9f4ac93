"""Shared fixtures: real vehicle processes on loopback, cleaned up whatever happens."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


class Processes:
    """Starts project processes and guarantees they are gone afterwards."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, *args: str, **kw) -> subprocess.Popen:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        p = subprocess.Popen(
            [sys.executable, *args],
            cwd=ROOT,
            env=env,
            stdout=kw.pop("stdout", subprocess.DEVNULL),
            stderr=kw.pop("stderr", subprocess.PIPE),
            **kw,
        )
        self.procs.append(p)
        return p

    def vehicle(
        self,
        instance: int = 0,
        speed: float = 4.0,
        home: tuple[float, float] | None = None,
        params: dict[str, float] | None = None,
        *extra: str,
    ) -> subprocess.Popen:
        args = [
            "-m",
            "vehicle_emulator",
            "--instance",
            str(instance),
            "--speed",
            str(speed),
            "--log-level",
            "WARNING",
        ]
        if home is not None:
            args += ["--home", f"{home[0]},{home[1]}"]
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
            for stream in (p.stdout, p.stderr):
                if stream is not None:
                    stream.close()


@pytest.fixture
def processes() -> Iterator[Processes]:
    procs = Processes()
    try:
        yield procs
    finally:
        procs.stop_all()
