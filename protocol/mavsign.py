"""MAVLink 2 message signing: keys, signing outgoing frames, checking incoming ones.

Both ends use this (the vehicle emulator and the GCS fleet). The wire format is
MAVLink 2's: a 13-byte block after the CRC, link id (1 byte), timestamp (6 bytes,
10 us units since 2015-01-01 00:00 UTC) and the first 6 bytes of
SHA-256(key + frame + link id + timestamp).

Why not pymavlink's own check (``MAVLink.check_signature``): it records a
stream's timestamp *before* comparing the signature, so one forged frame with a
timestamp far in the future makes every later genuine frame of that stream look
like a replay (a denial of service needing no key); and its
``allow_unsigned_callback`` also decides for wrongly signed frames. Here, as in
the C library PX4 uses, the signature is checked first and only a frame that
carries a good one moves the stream's timestamp; a wrongly signed frame is
always rejected, whatever is allowed unsigned.

Outgoing frames are signed by pymavlink (``MAVLink.signing``), with the
timestamp moved up to the wall clock before each frame (pymavlink only adds 1
per frame, which falls behind real time and makes a peer that starts later
reject the stream as more than a minute old).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

KEY_LEN = 32
SIGNATURE_BLOCK_LEN = 13
IFLAG_SIGNED = 0x01
MAGIC_V2 = 0xFD
EPOCH_2015 = 1420070400  # 2015-01-01 00:00:00 UTC, the signing epoch
NEW_STREAM_MAX_AGE = 6000 * 1000  # 1 minute in 10 us units, as the C library
MAX_STREAMS = 64  # (link id, sysid, compid) streams remembered; only good signatures add one
ENV_KEY = "UAV_HUNT_SIGNING_KEY"


class SigningKeyError(ValueError):
    """A signing key that cannot be used; the message says why."""


def now_timestamp() -> int:
    """The signing clock now: 10 us units since 2015-01-01 (wall clock)."""
    return int((max(time.time(), EPOCH_2015) - EPOCH_2015) * 100_000)


def parse_key(data: bytes) -> bytes:
    """A 32-byte key from a key file's contents: 32 raw bytes or 64 hex characters."""
    text = data.strip()
    if len(text) == 2 * KEY_LEN:
        try:
            key = bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            key = b""
        if len(key) == KEY_LEN:
            return _usable(key)
    if len(data) == KEY_LEN:
        return _usable(bytes(data))
    raise SigningKeyError(f"expected 32 raw bytes or 64 hex characters, got {len(data)} bytes")


def parse_key_hex(text: str) -> bytes:
    """A 32-byte key from 64 hex characters (the environment variable's form)."""
    try:
        key = bytes.fromhex(text.strip())
    except ValueError:
        raise SigningKeyError("not hexadecimal") from None
    if len(key) != KEY_LEN:
        raise SigningKeyError(f"expected 64 hex characters (32 bytes), got {len(key)} bytes")
    return _usable(key)


def _usable(key: bytes) -> bytes:
    if key == bytes(KEY_LEN):
        raise SigningKeyError("an all-zero key means 'signing off' in MAVLink; use a real key")
    return key


def load_key_file(path: str | Path) -> bytes:
    """The key in ``path`` (32 raw bytes or 64 hex characters)."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise SigningKeyError(f"cannot read {path}: {e.strerror or e}") from None
    try:
        return parse_key(data)
    except SigningKeyError as e:
        raise SigningKeyError(f"{path}: {e}") from None


def key_from_env(environ: dict[str, str] | None = None) -> bytes | None:
    """The key in ``UAV_HUNT_SIGNING_KEY`` (hex), or None when it is unset or empty."""
    text = (os.environ if environ is None else environ).get(ENV_KEY, "")
    if not text.strip():
        return None
    try:
        return parse_key_hex(text)
    except SigningKeyError as e:
        raise SigningKeyError(f"{ENV_KEY}: {e}") from None


def is_signed(frame: bytes | bytearray) -> bool:
    """Whether a raw frame is MAVLink 2 with the signed flag set."""
    return len(frame) > 2 and frame[0] == MAGIC_V2 and bool(frame[2] & IFLAG_SIGNED)


def signature_tag(key: bytes, frame_without_tag: bytes | bytearray) -> bytes:
    """The 6-byte tag: SHA-256(key + header + payload + CRC + link id + timestamp)[:6]."""
    return hashlib.sha256(key + bytes(frame_without_tag)).digest()[:6]


@dataclass
class SignatureChecker:
    """Checks incoming signed frames against one key; remembers each stream's last timestamp.

    Share one checker between the links of one system so that a frame recorded on
    one link and replayed on another is a replay too (PX4 keeps one table).
    """

    key: bytes
    timestamp: int = field(default_factory=now_timestamp)  # our clock: max of seen and wall
    streams: dict[tuple[int, int, int], int] = field(default_factory=dict)

    def check(self, frame: bytes | bytearray, src_system: int, src_component: int) -> str:
        """``"ok"``, or why the frame is refused: ``"unsigned"``, ``"bad_signature"``,
        ``"replay"`` (timestamp not newer than the stream's last), ``"stale"`` (a new
        stream more than a minute behind our clock) or ``"streams_full"``."""
        if not is_signed(frame) or len(frame) < SIGNATURE_BLOCK_LEN + 12:
            return "unsigned"
        tag = signature_tag(self.key, frame[:-6])
        if not hmac.compare_digest(tag, bytes(frame[-6:])):
            return "bad_signature"
        link_id = frame[-13]
        ts = int.from_bytes(frame[-12:-6], "little")
        stream = (link_id, src_system, src_component)
        last = self.streams.get(stream)
        if last is None:
            self.timestamp = max(self.timestamp, now_timestamp())
            if ts + NEW_STREAM_MAX_AGE < self.timestamp:
                return "stale"
            if len(self.streams) >= MAX_STREAMS:
                return "streams_full"
        elif ts <= last:
            return "replay"
        self.streams[stream] = ts
        self.timestamp = max(self.timestamp, ts)
        return "ok"


def enable_outgoing(mav: Any, key: bytes, link_id: int) -> None:
    """Make a pymavlink ``MAVLink`` object sign what it packs (see :func:`prepare_send`)."""
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id & 0xFF
    mav.signing.timestamp = now_timestamp()
    mav.signing.allow_unsigned_callback = None


def prepare_send(mav: Any) -> None:
    """Before packing a frame: move the signing timestamp up to the wall clock."""
    if mav.signing.sign_outgoing:
        mav.signing.timestamp = max(mav.signing.timestamp, now_timestamp())


__all__ = [
    "ENV_KEY",
    "KEY_LEN",
    "SigningKeyError",
    "SignatureChecker",
    "enable_outgoing",
    "is_signed",
    "key_from_env",
    "load_key_file",
    "now_timestamp",
    "parse_key",
    "parse_key_hex",
    "prepare_send",
    "signature_tag",
]
