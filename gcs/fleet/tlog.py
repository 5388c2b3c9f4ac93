"""Telemetry logs (.tlog): each record is an 8-byte big-endian microsecond Unix timestamp
followed by one raw MAVLink frame, as MAVProxy and QGroundControl write them."""

from __future__ import annotations

import logging
import struct
import time
from datetime import UTC, datetime
from pathlib import Path

log = logging.getLogger(__name__)
_STAMP = struct.Struct(">Q")


def tlog_path(directory: str | Path, sysid: int, started: datetime | None = None) -> Path:
    """``<dir>/<UTC start>-sysid<N>.tlog``; a new file per session, never overwriting."""
    started = started or datetime.now(UTC)
    stem = f"{started:%Y%m%d-%H%M%S}-sysid{sysid:03d}"
    path = Path(directory) / f"{stem}.tlog"
    n = 1
    while path.exists():
        path = Path(directory) / f"{stem}-{n}.tlog"
        n += 1
    return path


class TlogWriter:
    """Writes a .tlog: each MAVLink frame after its microsecond timestamp."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "xb")  # noqa: SIM115 - closed by close()
        self.records = 0
        log.info("recording %s", self.path)

    def write(self, frame: bytes | bytearray, t_us: int | None = None) -> None:
        if self._file.closed:
            return
        stamp = time.time_ns() // 1000 if t_us is None else t_us
        self._file.write(_STAMP.pack(stamp) + bytes(frame))
        self.records += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()
            log.info("closed %s (%d frames)", self.path, self.records)

    @property
    def closed(self) -> bool:
        return self._file.closed
