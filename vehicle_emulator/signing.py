"""The vehicle's MAVLink 2 signing policy, as PX4's (mavlink_sign_control.cpp).

Without a key nothing is checked and nothing is signed (PX4 with no key, and
what MAVSDK, which cannot sign, needs). With a key (``--signing-key FILE``, or
one SETUP_SIGNING, see below) the vehicle

- signs every frame it sends, on both links;
- accepts a frame only when it carries a good signature under the key with a
  timestamp newer than the last one of its stream (link id, sysid, compid;
  one table for both links, so a frame recorded on one link and replayed on the
  other is a replay too); a new stream may start at most a minute behind the
  vehicle's clock;
- lets through unsigned exactly what PX4 lets through unsigned: RADIO_STATUS,
  ADSB_VEHICLE and COLLISION (PX4's ``unsigned_messages``; HEARTBEAT and
  COMMAND_ACK are *not* on it). The emulator handles none of them, and an
  unsigned frame never moves a link's telemetry to its sender;
- rejects a wrongly signed frame always, even of a type allowed unsigned
  (pymavlink would ask its allow-unsigned callback for those; the C library
  does too, but forging a bad tag is no better than sending none, so nothing
  is lost by refusing it, and counting it apart shows an attack or a wrong key).

SETUP_SIGNING: PX4 takes it only over USB. The emulator has no USB; it takes it
only on the GCS link (18570+i), only while no key is set (the first key is
provisioned like plugging in a cable; a set key is changed only by restarting
with another ``--signing-key``), only addressed to this vehicle by sysid (not
broadcast), and never an all-zero key. An unsigned vehicle is open to every
local process anyway; whoever can reach its GCS port first can claim it: give
the key on the command line where that matters.
"""

from __future__ import annotations

import logging

from protocol.mavlink import mavlink
from protocol.mavsign import KEY_LEN, SignatureChecker, now_timestamp

log = logging.getLogger(__name__)
M = mavlink

# PX4's mavlink_sign_control.cpp: messages accepted unsigned while signing is on.
UNSIGNED_ALLOWED = frozenset(
    {M.MAVLINK_MSG_ID_RADIO_STATUS, M.MAVLINK_MSG_ID_ADSB_VEHICLE, M.MAVLINK_MSG_ID_COLLISION}
)
SETUP_SIGNING_LINK = "gcs"


class VehicleSigning:
    """The key (or none) of one vehicle and the replay table shared by its links."""

    def __init__(self, key: bytes | None = None) -> None:
        self.key: bytes | None = None
        self.checker: SignatureChecker | None = None
        self._listeners: list = []
        if key is not None:
            self.set_key(key)

    @property
    def enabled(self) -> bool:
        return self.key is not None

    def on_key(self, callback) -> None:
        """Call ``callback(key)`` when a key is set (now, if one already is)."""
        self._listeners.append(callback)
        if self.key is not None:
            callback(self.key)

    def set_key(self, key: bytes, initial_timestamp: int = 0) -> None:
        if len(key) != KEY_LEN or key == bytes(KEY_LEN):
            raise ValueError("a signing key is 32 bytes, not all zero")
        self.key = bytes(key)
        self.checker = SignatureChecker(self.key, max(initial_timestamp, now_timestamp()))
        for cb in self._listeners:
            cb(self.key)

    def admit(self, msg) -> str:
        """``"open"`` (no key), ``"ok"`` (good signature), ``"unsigned_allowed"``, or the
        reason the frame is refused (see :meth:`SignatureChecker.check`)."""
        if self.checker is None:
            return "open"
        buf = msg.get_msgbuf()
        verdict = self.checker.check(buf, msg.get_srcSystem(), msg.get_srcComponent())
        if verdict == "unsigned" and msg.get_msgId() in UNSIGNED_ALLOWED:
            return "unsigned_allowed"
        return verdict

    def setup_signing(self, link_name: str, msg, sysid: int) -> str:
        """Apply a SETUP_SIGNING if this link may provision a key; the outcome, for the log."""
        if link_name != SETUP_SIGNING_LINK:
            return f"refused: only on the {SETUP_SIGNING_LINK} link"
        if self.enabled:
            return "refused: a key is already set (restart with --signing-key to change it)"
        if msg.target_system != sysid:
            return "refused: not addressed to this vehicle"
        key = bytes(msg.secret_key)
        if len(key) != KEY_LEN or key == bytes(KEY_LEN):
            return "refused: the key is empty"
        self.set_key(key, int(msg.initial_timestamp))
        return "accepted"


__all__ = ["SETUP_SIGNING_LINK", "UNSIGNED_ALLOWED", "VehicleSigning"]
