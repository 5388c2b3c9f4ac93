"""MAVLink 2 signing against the vehicle process, as PX4 does it (vehicle_emulator.signing).

A vehicle started with ``--signing-key`` acts only on frames signed with its key
and a fresh timestamp: a rogue unsigned client, a replayed signed frame and a
wrongly signed one are ignored (no ACK, no arm, no setpoint, no telemetry).
"""

from __future__ import annotations

import os
import time

import pytest

from protocol.mavlink import mavlink
from protocol.mavsign import now_timestamp
from protocol.px4 import MainMode
from tests.mavclient import MavClient, RawPeer, pack_frame, position_target

M = mavlink
SPEED = 4.0
KEY = bytes(range(1, 33))
OTHER_KEY = bytes(range(101, 133))
pytestmark = pytest.mark.timeout(120)


@pytest.fixture
def key_file(tmp_path):
    path = tmp_path / "signing.key"
    path.write_text(KEY.hex() + "\n")
    return path


@pytest.fixture
def signed_vehicle(processes, key_file):
    p = processes.vehicle(0, SPEED, None, None, "--signing-key", str(key_file))
    c = MavClient(14540, sysid=1, signing_key=KEY, link_id=3)
    rogue = RawPeer(14580)
    try:
        c.wait("HEARTBEAT", 10)
        yield (processes, p), c, rogue
    finally:
        rogue.close()
        c.close()


def _armed(c: MavClient) -> bool:
    c.drain()
    return bool(c.wait("HEARTBEAT", 5).base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)


def _arm_cmd(value: float = 1.0):
    return M.MAVLink_command_long_message(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, value,
                                          0, 0, 0, 0, 0, 0)


def _acks(peer: RawPeer, timeout: float = 1.0) -> list:
    return [m for m in peer.recv_all(timeout) if m.get_type() == "COMMAND_ACK"]


def test_signed_client_flies_and_telemetry_is_signed(signed_vehicle):
    _, c, _ = signed_vehicle
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert _armed(c)
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED
    sig = c.conn.mav.signing
    assert sig.goodsig_count > 50 and sig.badsig_count == 0  # everything it heard was signed


def test_rogue_unsigned_client_is_ignored(signed_vehicle):
    p, c, rogue = signed_vehicle
    hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    for seq in range(20):
        rogue.send(pack_frame(hb, 246, 190, seq=seq))
        rogue.send(pack_frame(_arm_cmd(), 246, 190, seq=seq))
        rogue.send(pack_frame(position_target(1, 0.0, 0.0, -5.0), 246, 190, seq=seq))
    heard = rogue.recv_all(1.0)
    assert heard == []  # no ACK, and no telemetry re-targeted to it
    assert not _armed(c)
    # Its setpoints never counted: in OFFBOARD (PX4 takes the mode while disarmed), arming
    # is refused for want of a recent setpoint ...
    assert c.set_mode(MainMode.OFFBOARD) == M.MAV_RESULT_ACCEPTED
    for _ in range(10):
        rogue.send(pack_frame(position_target(1, 0.0, 0.0, -5.0), 246, 190))
    arm = M.MAV_CMD_COMPONENT_ARM_DISARM
    assert c.command(arm, 1) == M.MAV_RESULT_TEMPORARILY_REJECTED
    # ... and accepted once the signed client sends one.
    c.send(position_target(1, 0.0, 0.0, -5.0))
    assert c.command(arm, 1) == M.MAV_RESULT_ACCEPTED
    assert c.command(arm, 0) == M.MAV_RESULT_ACCEPTED
    # The real client kept its telemetry all along.
    c.drain()
    n0 = time.monotonic()
    got = 0
    while time.monotonic() - n0 < 0.5:
        if c.recv(0.5) is not None:
            got += 1
    assert got > 20


def test_replayed_and_wrongly_signed_frames_are_ignored(signed_vehicle):
    p, c, _ = signed_vehicle
    # Genuine signed frames move the link they arrive on to their sender: send them on the
    # GCS link (18570) and watch the vehicle on the offboard one.
    rogue = RawPeer(18570)
    t0 = now_timestamp()
    arm = pack_frame(_arm_cmd(1.0), 246, 190, key=KEY, link_id=9, timestamp=t0)
    rogue.send(arm)  # genuine the first time: the vehicle arms and answers its sender
    acks = _acks(rogue)
    assert [a.result for a in acks] == [M.MAV_RESULT_ACCEPTED]
    assert _armed(c)
    disarm = pack_frame(_arm_cmd(0.0), 246, 190, key=KEY, link_id=9, timestamp=t0 + 1)
    rogue.send(disarm)
    assert [a.result for a in _acks(rogue)] == [M.MAV_RESULT_ACCEPTED]
    assert not _armed(c)

    rogue.send(arm)  # replayed: same timestamp, refused
    rogue.send(arm, port=14580)  # replayed on the other link: one table, refused too
    old = pack_frame(_arm_cmd(1.0), 246, 191, key=KEY, link_id=9, timestamp=t0 - 7_000_000)
    rogue.send(old)  # a new stream more than a minute old: refused
    wrong = pack_frame(_arm_cmd(1.0), 246, 190, key=OTHER_KEY, link_id=9, timestamp=t0 + 10**9)
    rogue.send(wrong)  # wrong key (and a far-future timestamp)
    assert _acks(rogue) == []
    assert not _armed(c)
    # The forged far-future timestamp did not poison the stream (pymavlink's check would).
    rogue.send(pack_frame(_arm_cmd(1.0), 246, 190, key=KEY, link_id=9, timestamp=t0 + 2))
    assert [a.result for a in _acks(rogue)] == [M.MAV_RESULT_ACCEPTED]
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED
    rogue.close()
    log = _log_when(p, "replay")
    assert "Traceback" not in log
    for link in ("gcs", "offboard"):
        for kind in ("replay", "stale", "bad_signature", "unsigned"):
            assert log.count(f"{link} link: dropped a frame ({kind}") <= 1  # one line per kind
    assert "gcs link: dropped a frame (replay" in log
    assert "offboard link: dropped a frame (replay" in log  # the cross-link replay


def _log_when(proc, word: str) -> str:
    """The vehicle's log once it mentions ``word`` (its first drop of a kind logs a line)."""
    processes, p = proc
    deadline = time.monotonic() + 5
    text = processes.log(p)
    while word not in text and time.monotonic() < deadline:
        time.sleep(0.05)  # polling the log file for the line, not waiting a fixed time
        text = processes.log(p)
    return text


def test_signed_gcs_flies_fig5(tmp_path, key_file):
    """`uav-hunt run fig5 --signing-key F`: every vehicle signs and enforces, the hunt captures."""
    import json
    import subprocess
    import sys

    out = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k != "UAV_HUNT_SIGNING_KEY"}
    r = subprocess.run(
        [sys.executable, "-m", "mission.cli", "run", "fig5", "--signing-key", str(key_file),
         "--out", str(out), "--no-plots", "--json"],
        capture_output=True, text=True, timeout=150, env=env,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    report = json.loads(r.stdout)
    assert report["captured"] is True
    for i in range(4):
        log = (out / "logs" / f"vehicle{i}.log").read_text()
        assert "MAVLink 2 signing on" in log
        assert "dropped a frame (unsigned" not in log  # the GCS never sent an unsigned frame
        assert "Traceback" not in log
    assert KEY.hex() not in "".join(p.read_text(errors="replace") for p in out.rglob("*.log"))
