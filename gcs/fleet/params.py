"""Parameter protocol: PARAM_REQUEST_READ / PARAM_SET, each answered by PARAM_VALUE.

PX4 encodes integer parameters byte-wise: the integer's little-endian bytes
sit unchanged in PARAM_VALUE's float field (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE).
A set is verified: the vehicle answers with the value it actually stored, and
anything else (out of range, refused) raises ParamError. 3 tries x 0.5 s (wall).
"""

from __future__ import annotations

import asyncio
import logging
import math
import struct
from collections.abc import Callable
from dataclasses import dataclass

from protocol.mavlink import MAVLinkMessage, mavlink

from .enums import ParamType
from .errors import ParamError

log = logging.getLogger(__name__)
M = mavlink


_INT_FORMATS = {
    ParamType.UINT8: "<B",
    ParamType.INT8: "<b",
    ParamType.UINT16: "<H",
    ParamType.INT16: "<h",
    ParamType.UINT32: "<I",
    ParamType.INT32: "<i",
}


def encode_param(value: float, param_type: ParamType) -> float:
    """The float to put in PARAM_SET.param_value (byte-wise for integer types)."""
    if not math.isfinite(value):
        raise ValueError(f"parameter value must be finite, got {value}")
    if param_type == ParamType.REAL32:
        return _float32(value)
    if value != round(value):
        raise ValueError(f"{param_type.name} parameter needs an integer, got {value}")
    raw = struct.pack(_INT_FORMATS[param_type], int(value)).ljust(4, b"\x00")
    return struct.unpack("<f", raw)[0]


def decode_param(raw: float, param_type: ParamType) -> int | float:
    """The value a PARAM_VALUE.param_value carries."""
    if param_type == ParamType.REAL32:
        return float(raw)
    fmt = _INT_FORMATS[param_type]
    data = struct.pack("<f", raw)[: struct.calcsize(fmt)]
    return struct.unpack(fmt, data)[0]


def _float32(value: float) -> float:
    return struct.unpack("<f", struct.pack("<f", value))[0]


@dataclass(frozen=True)
class ParamValue:
    """A parameter as PARAM_VALUE reports it: name, decoded value, type, index, count."""

    name: str
    value: int | float
    type: ParamType
    index: int
    count: int


def param_name(raw: str | bytes) -> str:
    if isinstance(raw, bytes | bytearray):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0]


class ParamClient:
    """One vehicle's parameter protocol: read and verified set, with retries."""

    def __init__(
        self,
        sysid: int,
        send: Callable[[MAVLinkMessage], bool],
        *,
        target_compid: int = M.MAV_COMP_ID_AUTOPILOT1,
        timeout_s: float = 0.5,
        tries: int = 3,
    ) -> None:
        self.sysid = sysid
        self._send = send
        self.target_compid = target_compid
        self.timeout_s = timeout_s
        self.tries = tries
        self.types: dict[str, ParamType] = {}  # learnt from every PARAM_VALUE
        self._waiting: dict[str, list[asyncio.Future[ParamValue]]] = {}
        self._locks: dict[str, asyncio.Lock] = {}

    def handle_param_value(self, m: MAVLinkMessage) -> None:
        name = param_name(m.param_id)
        try:
            ptype = ParamType(m.param_type)
        except ValueError:
            log.debug("vehicle %d: %s has unsupported type %d", self.sysid, name, m.param_type)
            return
        self.types[name] = ptype
        value = ParamValue(
            name, decode_param(m.param_value, ptype), ptype, m.param_index, m.param_count
        )
        for fut in self._waiting.pop(name, []):
            if not fut.done():
                fut.set_result(value)

    async def get(self, name: str) -> ParamValue:
        _check_name(self.sysid, name)
        async with self._lock(name):
            return await self._exchange(
                name,
                lambda: M.MAVLink_param_request_read_message(
                    self.sysid, self.target_compid, name.encode(), -1
                ),
            )

    async def set(self, name: str, value: float, param_type: ParamType | None = None) -> ParamValue:
        """Set and verify; the type is learnt with a read first if not given or known."""
        _check_name(self.sysid, name)
        if param_type is None:
            param_type = self.types.get(name) or (await self.get(name)).type
        try:
            raw = encode_param(value, param_type)
        except ValueError as e:
            raise ParamError(self.sysid, name, str(e)) from None
        wanted = decode_param(raw, param_type)
        async with self._lock(name):
            stored = await self._exchange(
                name,
                lambda: M.MAVLink_param_set_message(
                    self.sysid, self.target_compid, name.encode(), raw, param_type
                ),
            )
        if stored.type != param_type or stored.value != wanted:
            raise ParamError(
                self.sysid,
                name,
                f"set to {wanted:g} ({param_type.name}) but the vehicle kept "
                f"{stored.value:g} ({stored.type.name})",
            )
        log.info("vehicle %d: %s = %g", self.sysid, name, stored.value)
        return stored

    def _lock(self, name: str) -> asyncio.Lock:
        return self._locks.setdefault(name, asyncio.Lock())

    async def _exchange(self, name: str, make) -> ParamValue:
        loop = asyncio.get_running_loop()
        for _ in range(self.tries):
            fut: asyncio.Future[ParamValue] = loop.create_future()
            self._waiting.setdefault(name, []).append(fut)
            self._send(make())
            try:
                async with asyncio.timeout(self.timeout_s):
                    return await fut
            except TimeoutError:
                continue
            finally:
                waiters = self._waiting.get(name)
                if waiters and fut in waiters:
                    waiters.remove(fut)
        raise ParamError(
            self.sysid,
            name,
            f"no PARAM_VALUE after {self.tries} tries x {self.timeout_s:g} s (unknown parameter?)",
        )


def _check_name(sysid: int, name: str) -> None:
    if not name or len(name.encode()) > 16:
        raise ParamError(sysid, name, "name must be 1..16 characters")
