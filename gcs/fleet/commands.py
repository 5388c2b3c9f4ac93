"""MAVLink command protocol: COMMAND_LONG / COMMAND_INT, matched COMMAND_ACK, retries.

As MAVSDK: up to 3 tries, 0.5 s each (wall clock); IN_PROGRESS extends the
wait without resending. One command of a given id is in flight per vehicle at
a time (an ack names only the command id), so calls of the same command queue.
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import Callable, Sequence

from protocol.mavlink import MAVLinkMessage, mavlink

from .enums import MavResult, command_name
from .errors import CommandError, CommandTimeout

log = logging.getLogger(__name__)
M = mavlink
NAN = math.nan
MAX_IN_PROGRESS = 20  # IN_PROGRESS acks accepted per try before giving up


class CommandClient:
    """One vehicle's MAVLink commands: COMMAND_LONG / COMMAND_INT, matched acks, retries."""

    def __init__(
        self,
        sysid: int,
        send: Callable[[MAVLinkMessage], bool],
        *,
        gcs_sysid: int,
        gcs_compid: int,
        target_compid: int = M.MAV_COMP_ID_AUTOPILOT1,
        timeout_s: float = 0.5,
        tries: int = 3,
    ) -> None:
        self.sysid = sysid
        self._send = send
        self._gcs = (gcs_sysid, gcs_compid)
        self.target_compid = target_compid
        self.timeout_s = timeout_s
        self.tries = tries
        self._pending: dict[int, asyncio.Queue[int]] = {}
        self._locks: dict[int, asyncio.Lock] = {}

    def handle_ack(self, ack: MAVLinkMessage) -> None:
        if ack.target_system not in (0, self._gcs[0]):
            return
        if ack.target_component not in (0, self._gcs[1]):
            return
        queue = self._pending.get(ack.command)
        if queue is None:
            log.debug("vehicle %d: unexpected ack for %s", self.sysid, command_name(ack.command))
            return
        queue.put_nowait(ack.result)

    async def command_long(
        self, command: int, params: Sequence[float] = (), *, check: bool = True
    ) -> MavResult:
        """Send COMMAND_LONG (missing params NaN); the ack's result, or CommandError if check."""
        p = [float(v) for v in params] + [NAN] * (7 - len(params))
        if len(p) != 7:
            raise ValueError(f"COMMAND_LONG takes 7 params, got {len(params)}")

        def make(attempt: int):
            return M.MAVLink_command_long_message(
                self.sysid, self.target_compid, command, min(attempt, 255), *p
            )

        return await self._run(command, make, check)

    async def command_int(
        self,
        command: int,
        frame: int,
        params: Sequence[float],
        x: int,
        y: int,
        z: float,
        *,
        check: bool = True,
    ) -> MavResult:
        """Send COMMAND_INT (params 1-4, x/y as degE7, z); result as command_long."""
        p = [float(v) for v in params] + [NAN] * (4 - len(params))
        if len(p) != 4:
            raise ValueError(f"COMMAND_INT takes 4 params, got {len(params)}")

        def make(attempt: int):
            return M.MAVLink_command_int_message(
                self.sysid, self.target_compid, frame, command, 0, 0, *p, x, y, z
            )

        return await self._run(command, make, check)

    async def _run(self, command: int, make, check: bool) -> MavResult:
        lock = self._locks.setdefault(command, asyncio.Lock())
        async with lock:
            result = await self._exchange(command, make)
        if result is None:
            raise CommandTimeout(self.sysid, command, self.tries, self.timeout_s)
        log.debug("vehicle %d: %s -> %s", self.sysid, command_name(command), result.name)
        if check and result != MavResult.ACCEPTED:
            raise CommandError(self.sysid, command, result)
        return result

    async def _exchange(self, command: int, make) -> MavResult | None:
        queue: asyncio.Queue[int] = asyncio.Queue()
        self._pending[command] = queue
        try:
            for attempt in range(self.tries):
                self._send(make(attempt))
                in_progress = 0
                while True:
                    try:
                        async with asyncio.timeout(self.timeout_s):
                            raw = await queue.get()
                    except TimeoutError:
                        break  # resend
                    try:
                        result = MavResult(raw)
                    except ValueError:
                        result = MavResult.FAILED
                    if result != MavResult.IN_PROGRESS:
                        return result
                    in_progress += 1
                    if in_progress > MAX_IN_PROGRESS:
                        return result
                log.debug(
                    "vehicle %d: no ack for %s (try %d)",
                    self.sysid,
                    command_name(command),
                    attempt + 1,
                )
            return None
        finally:
            del self._pending[command]
