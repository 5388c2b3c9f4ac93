"""One vehicle's UDP MAVLink link on the fleet's event loop.

An asyncio datagram endpoint per vehicle; pymavlink MAVLink objects encode and
parse (robust parsing, the parser buffer reset per datagram so a bad datagram
never corrupts the next). Only frames from the expected system id are passed
on: with PX4's port layout one socket can receive other vehicles' traffic.
Every frame passed on or sent is appended to the link's tlog, if any.

With a signing key (MAVLink 2 signing, :mod:`protocol.mavsign`) every frame
sent is signed, and only frames with a good signature and a fresh timestamp
are passed on; unsigned ones are dropped and counted (``stats["unsigned"]``),
except RADIO_STATUS, which radios inject unsigned (PX4 allows it too).
Wrongly signed frames and replays are dropped whatever their type.

Decoding is the link's main cost (pymavlink builds a Python object per frame), so only
the messages the fleet reads (``FLEET_MESSAGES``; ``decode`` chooses others, None
decodes all) are handed to pymavlink's parser. The MAVLink 2 header is peeked first:
a frame from another system is dropped (``stats["foreign"]``) and one of a message the
fleet does not read is only written to the tlog (``stats["skipped"]``; with signing its
signature is still checked), neither ever decoded. A datagram that is not a sequence of
whole MAVLink 2 frames (MAVLink 1, garbage) takes the full parser as before.
"""

from __future__ import annotations

import asyncio
import logging
from collections import Counter
from collections.abc import Callable

from protocol.mavlink import MAVLinkMessage, mavlink
from protocol.mavsign import SignatureChecker, enable_outgoing, prepare_send

from .connection import ConnectionSpec
from .errors import EndpointError
from .tlog import TlogWriter

log = logging.getLogger(__name__)
M = mavlink
Address = tuple[str, int]
UNSIGNED_ALLOWED = frozenset({M.MAVLINK_MSG_ID_RADIO_STATUS})
# What the fleet reads: the telemetry tracker's messages, acks, parameters, radio status.
FLEET_MESSAGES = frozenset({
    M.MAVLINK_MSG_ID_HEARTBEAT,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    M.MAVLINK_MSG_ID_SYS_STATUS,
    M.MAVLINK_MSG_ID_BATTERY_STATUS,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    M.MAVLINK_MSG_ID_ATTITUDE,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
    M.MAVLINK_MSG_ID_HOME_POSITION,
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    M.MAVLINK_MSG_ID_STATUSTEXT,
    M.MAVLINK_MSG_ID_COMMAND_ACK,
    M.MAVLINK_MSG_ID_PARAM_VALUE,
    M.MAVLINK_MSG_ID_RADIO_STATUS,
})
_STX_V2 = 0xFD
_HEADER_V2 = 10  # STX, len, incompat, compat, seq, sysid, compid, msgid (3 bytes)
_SIGNED = 0x01  # MAVLINK_IFLAG_SIGNED


def split_v2(data: bytes) -> list[tuple[int, int, int, int, int]] | None:
    """The frames of a datagram of whole MAVLink 2 frames, from their headers alone:
    ``(start, end, sysid, compid, msgid)`` each; None if it is anything else (a MAVLink 1
    frame, a partial frame, garbage), for the full parser to sort out."""
    out = []
    i, n = 0, len(data)
    while i < n:
        if data[i] != _STX_V2 or i + _HEADER_V2 > n:
            return None
        end = i + _HEADER_V2 + data[i + 1] + 2 + (13 if data[i + 2] & _SIGNED else 0)
        if end > n:
            return None
        msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
        out.append((i, end, data[i + 5], data[i + 6], msgid))
        i = end
    return out


class MavlinkLink(asyncio.DatagramProtocol):
    """One vehicle's UDP MAVLink link: parses, filters by system id, sends, logs to tlog."""

    def __init__(
        self,
        spec: ConnectionSpec,
        sysid: int,
        on_message: Callable[[MAVLinkMessage], None],
        *,
        gcs_sysid: int,
        gcs_compid: int,
        tlog: TlogWriter | None = None,
        signing_key: bytes | None = None,
        link_id: int = 0,
        decode: frozenset[int] | None = FLEET_MESSAGES,
    ) -> None:
        self.spec = spec
        self.decode = decode
        self.sysid = sysid
        self.on_message = on_message
        self.tlog = tlog
        self.stats: Counter[str] = Counter()
        self._mav = M.MAVLink(None, srcSystem=gcs_sysid, srcComponent=gcs_compid)
        self._mav.robust_parsing = True
        # Parsing and packing apart: the packer signs, the parser leaves checks to _checker.
        self._packer = M.MAVLink(None, srcSystem=gcs_sysid, srcComponent=gcs_compid)
        self._checker: SignatureChecker | None = None
        if signing_key is not None:
            enable_outgoing(self._packer, signing_key, link_id)
            self._checker = SignatureChecker(signing_key)
        self._transport: asyncio.DatagramTransport | None = None
        self._closed: asyncio.Future[None] | None = None
        # udpin learns the vehicle's address from its frames; udpout knows it.
        self.remote: Address | None = (spec.host, spec.port) if spec.mode == "udpout" else None

    # -- lifecycle --
    async def open(self) -> None:
        loop = asyncio.get_running_loop()
        addr = (self.spec.host, self.spec.port)
        try:
            if self.spec.mode == "udpin":
                await loop.create_datagram_endpoint(lambda: self, local_addr=addr)
            else:
                await loop.create_datagram_endpoint(lambda: self, remote_addr=addr)
        except OSError as e:
            verb = "listen on" if self.spec.mode == "udpin" else "send to"
            raise EndpointError(
                f"vehicle {self.sysid}: cannot {verb} UDP {addr[0]}:{addr[1]} ({self.spec}): "
                f"{e.strerror or e}"
            ) from e
        log.debug("vehicle %d: %s open", self.sysid, self.spec)

    def close(self) -> None:
        """Start closing; the socket is released once wait_closed() returns."""
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    async def wait_closed(self) -> None:
        if self._closed is not None:
            await self._closed

    @property
    def is_open(self) -> bool:
        return self._transport is not None

    # -- asyncio protocol --
    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = transport  # type: ignore[assignment]
        self._closed = asyncio.get_running_loop().create_future()

    def connection_lost(self, exc: Exception | None) -> None:
        self._transport = None
        if self._closed is not None and not self._closed.done():
            self._closed.set_result(None)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable from an earlier send (vehicle not up yet): UDP drops it.
        self.stats["tx_error"] += 1
        log.debug("vehicle %d: %s: %s", self.sysid, self.spec, exc)

    def datagram_received(self, data: bytes, addr: Address) -> None:
        frames = split_v2(data) if self.decode is not None else None
        if frames is None:
            self._deliver(self._parse(data), addr)
            return
        wanted = self.decode
        assert wanted is not None
        keep: list[bytes] = []
        for start, end, sysid, compid, msgid in frames:
            if sysid != self.sysid:
                self.stats["foreign"] += 1
            elif msgid in wanted:
                keep.append(data[start:end])
            else:
                frame = data[start:end]
                if self._checker is not None and not self._signed_ok(frame, sysid, compid,
                                                                     msgid):
                    continue
                self.stats["skipped"] += 1
                if self.spec.mode == "udpin":
                    self.remote = addr
                if self.tlog is not None:
                    self.tlog.write(frame)
        if keep:
            self._deliver(self._decode_frames(keep), addr)

    def _decode_frames(self, frames: list[bytes]) -> list[MAVLinkMessage]:
        """Whole frames (found by :func:`split_v2`) decoded one by one, without pymavlink's
        byte-by-byte parser; one with a bad checksum or an unknown id is counted and dropped."""
        out = []
        for frame in frames:
            try:
                msg = self._mav.decode(bytearray(frame))
            except Exception:  # pymavlink raises MAVError (checksum, length, unknown id)
                self.stats["bad_frame"] += 1
                continue
            out.append(msg)
        return out

    def _signed_ok(self, frame: bytes | bytearray, sysid: int, compid: int, msgid: int) -> bool:
        assert self._checker is not None
        verdict = self._checker.check(frame, sysid, compid)
        if verdict == "unsigned" and msgid in UNSIGNED_ALLOWED:
            verdict = "ok"
        if verdict != "ok":
            self.stats[verdict] += 1
            if self.stats[verdict] == 1:
                name = getattr(mavlink.mavlink_map.get(msgid), "msgname", str(msgid))
                log.warning("vehicle %d: dropped a %s frame (%s); further ones are counted",
                            self.sysid, verdict, name)
            return False
        return True

    def _deliver(self, msgs: list[MAVLinkMessage], addr: Address) -> None:
        for msg in msgs:
            if msg.get_srcSystem() != self.sysid:
                self.stats["foreign"] += 1
                continue
            if self._checker is not None and not self._signed_ok(
                msg.get_msgbuf(), msg.get_srcSystem(), msg.get_srcComponent(), msg.get_msgId()
            ):
                continue
            self.stats["rx"] += 1
            if self.spec.mode == "udpin":
                self.remote = addr
            if self.tlog is not None:
                self.tlog.write(msg.get_msgbuf())
            try:
                self.on_message(msg)
            except Exception:  # one bad message must not take the link down
                self.stats["handler_error"] += 1
                log.exception("vehicle %d: error handling %s", self.sysid, msg.get_type())

    def _parse(self, data: bytes) -> list[MAVLinkMessage]:
        p = self._mav
        try:
            msgs = p.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some malformed frames despite robust parsing
            msgs = []
            self.stats["bad_frame"] += 1
        # A datagram holds whole frames: never carry a partial frame into the next one.
        if len(p.buf) > p.buf_index:
            self.stats["truncated"] += 1
        p.buf = bytearray()
        p.buf_index = 0
        p.expected_length = M.HEADER_LEN_V1 + 2
        p.have_prefix_error = False
        good = []
        for m in msgs:
            t = m.get_type()
            if t == "BAD_DATA" or t.startswith("UNKNOWN"):
                self.stats["bad_frame"] += 1
            else:
                good.append(m)
        return good

    # -- sending --
    def send(self, msg: MAVLinkMessage) -> bool:
        """Encode and send one message; False if there is nowhere (yet) to send it."""
        if self._transport is None or self.remote is None:
            self.stats["tx_dropped"] += 1
            return False
        mav = self._packer
        prepare_send(mav)
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) % 256
        if self.spec.mode == "udpout":
            self._transport.sendto(buf)
        else:
            self._transport.sendto(buf, self.remote)
        self.stats["tx"] += 1
        if self.tlog is not None:
            self.tlog.write(buf)
        return True
