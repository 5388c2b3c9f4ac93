"""protocol.mavsign as the fleet uses it: keys, signing and checking, without processes."""

from __future__ import annotations

import pytest

from protocol.mavlink import mavlink
from protocol.mavsign import (
    SignatureChecker,
    SigningKeyError,
    key_from_env,
    load_key_file,
    now_timestamp,
    parse_key,
)
from tests.mavclient import pack_frame

M = mavlink
KEY = bytes(range(32))[::-1]


def _hb(key=KEY, ts=None, link_id=0, comp=1):
    msg = M.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3)
    return pack_frame(msg, 1, comp, key=key, link_id=link_id, timestamp=ts)


def test_key_forms(tmp_path):
    assert parse_key(KEY) == KEY
    assert parse_key(KEY.hex().encode() + b"\n") == KEY
    f = tmp_path / "k"
    f.write_text(KEY.hex().upper())
    assert load_key_file(f) == KEY
    assert key_from_env({"UAV_HUNT_SIGNING_KEY": KEY.hex()}) == KEY
    assert key_from_env({}) is None
    for bad in (b"short", bytes(32), b"zz" * 32):
        with pytest.raises(SigningKeyError):
            parse_key(bad)
    with pytest.raises(SigningKeyError, match="UAV_HUNT_SIGNING_KEY"):
        key_from_env({"UAV_HUNT_SIGNING_KEY": "abc"})


def test_checker_accepts_fresh_rejects_replay_stale_and_forged():
    c = SignatureChecker(KEY)
    t = now_timestamp()
    assert c.check(_hb(ts=t), 1, 1) == "ok"
    assert c.check(_hb(ts=t), 1, 1) == "replay"
    assert c.check(_hb(ts=t + 1), 1, 1) == "ok"
    assert c.check(_hb(key=None), 1, 1) == "unsigned"
    assert c.check(_hb(ts=t - 7_000_000, comp=2), 1, 2) == "stale"  # new stream, > 1 min old
    # A forged frame far in the future does not poison the stream (pymavlink's would).
    assert c.check(_hb(key=bytes(range(1, 33)), ts=t + 10**12), 1, 1) == "bad_signature"
    assert c.check(_hb(ts=t + 2), 1, 1) == "ok"
    assert c.check(_hb(ts=t + 2, link_id=1), 1, 1) == "ok"  # another link id: its own stream


def test_fleet_config_refuses_a_bad_key():
    from gcs.fleet.config import FleetConfig

    with pytest.raises(ValueError, match="signing_key"):
        FleetConfig(signing_key=b"x" * 31)
    assert "signing_key" not in repr(FleetConfig(signing_key=KEY))  # never printed
