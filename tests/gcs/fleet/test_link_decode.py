"""The link decodes only what the fleet reads: header peeking, foreign and skipped frames."""

from __future__ import annotations

from gcs.fleet.connection import parse_connection
from gcs.fleet.link import FLEET_MESSAGES, MavlinkLink, split_v2
from protocol.mavlink import mavlink as M


def _frame(sysid: int, msg) -> bytes:
    mav = M.MAVLink(None, srcSystem=sysid, srcComponent=1)
    return bytes(msg.pack(mav))


def _hb():
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 0, 0, 4, 3)


def _vfr():
    return M.MAVLink_vfr_hud_message(1.0, 2.0, 90, 50, 3.0, 0.5)


def _pos():
    return M.MAVLink_local_position_ned_message(1000, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3)


class _Tlog:
    def __init__(self) -> None:
        self.frames: list[bytes] = []

    def write(self, buf) -> None:
        self.frames.append(bytes(buf))


def _link(decode=FLEET_MESSAGES):
    got = []
    link = MavlinkLink(parse_connection("udpin://127.0.0.1:14540"), 1, got.append,
                       gcs_sysid=255, gcs_compid=190, decode=decode)
    tlog = _Tlog()
    link.tlog = tlog  # type: ignore[assignment]
    return link, got, tlog


def test_split_v2_reads_frames_from_their_headers():
    data = _frame(1, _hb()) + _frame(2, _pos())
    frames = split_v2(data)
    assert frames is not None and len(frames) == 2
    assert [(f[2], f[4]) for f in frames] == [(1, 0), (2, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED)]
    assert frames[1][1] == len(data)
    assert split_v2(data[:-1]) is None  # a partial frame: the full parser's case
    assert split_v2(b"\xfe\x09junk") is None  # MAVLink 1 / garbage


def test_only_read_messages_are_decoded_others_only_logged():
    link, got, tlog = _link()
    data = _frame(1, _hb()) + _frame(1, _vfr()) + _frame(3, _pos()) + _frame(1, _pos())
    link.datagram_received(data, ("127.0.0.1", 14580))
    assert [m.get_type() for m in got] == ["HEARTBEAT", "LOCAL_POSITION_NED"]
    assert got[1].x == 1.0 and got[1].get_srcSystem() == 1
    assert link.stats["rx"] == 2 and link.stats["skipped"] == 1 and link.stats["foreign"] == 1
    assert len(tlog.frames) == 3  # the VFR_HUD is in the tlog, the foreign frame is not
    assert link.remote == ("127.0.0.1", 14580)


def test_decode_none_decodes_everything_and_garbage_still_counts():
    link, got, _ = _link(decode=None)
    link.datagram_received(_frame(1, _hb()) + _frame(1, _vfr()), ("127.0.0.1", 14580))
    assert [m.get_type() for m in got] == ["HEARTBEAT", "VFR_HUD"]
    link2, got2, _ = _link()
    link2.datagram_received(b"\xfd\x05garbage-that-is-not-a-frame", ("127.0.0.1", 14580))
    assert got2 == [] and link2.stats["rx"] == 0


def test_a_frame_with_a_bad_checksum_is_dropped_and_counted():
    link, got, _ = _link()
    bad = bytearray(_frame(1, _pos()))
    bad[-1] ^= 0xFF
    link.datagram_received(bytes(bad) + _frame(1, _hb()), ("127.0.0.1", 14580))
    assert [m.get_type() for m in got] == ["HEARTBEAT"]
    assert link.stats["bad_frame"] == 1
