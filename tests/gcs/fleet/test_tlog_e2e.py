"""Per-vehicle telemetry logs: every frame in and out, readable by pymavlink."""

from __future__ import annotations

import time

import pytest

from gcs.fleet import Fleet
from protocol.mavlink import mavutil

SPEED = 4.0
pytestmark = pytest.mark.timeout(60)


async def test_tlog_records_both_directions_and_parses(processes, tmp_path):
    processes.vehicle(20, SPEED, None, None, "--no-world")
    processes.vehicle(21, SPEED, (5, 5), None, "--no-world")
    t_start = time.time()
    async with Fleet(count=2, first_instance=20, speed_factor=SPEED, tlog_dir=tmp_path) as fleet:
        await fleet.wait_connected(15.0)
        v = fleet[21]
        assert v.tlog_path is not None and v.tlog_path.parent == tmp_path
        await v.get_param("MPC_XY_P")
        await v.wait_vehicle_time(3.0)  # a few heartbeats each way
        path = v.tlog_path
    t_end = time.time()
    stats = v.link_stats
    assert v.tlog is not None and v.tlog.closed
    assert len(list(tmp_path.glob("*.tlog"))) == 2  # one per vehicle

    log = mavutil.mavlink_connection(str(path))
    frames, by_src, types, stamps = 0, {}, set(), []
    try:
        while (m := log.recv_match(blocking=False)) is not None:
            if m.get_type() == "BAD_DATA":
                continue
            frames += 1
            key = (m.get_srcSystem(), m.get_type())
            by_src[key] = by_src.get(key, 0) + 1
            types.add(m.get_type())
            stamps.append(m._timestamp)
    finally:
        log.close()
    assert by_src.get((21, "HEARTBEAT"), 0) >= 3
    assert by_src.get((255, "HEARTBEAT"), 0) >= 2  # ours, sent
    assert (255, "PARAM_REQUEST_READ") in by_src and (21, "PARAM_VALUE") in by_src
    assert (255, "COMMAND_LONG") in by_src and (21, "COMMAND_ACK") in by_src
    assert not any(src == 22 for src, _ in by_src)  # only this vehicle's traffic
    # Nothing lost, nothing extra: what the fleet read, what it only logged (messages it
    # does not read are written to the tlog undecoded), and what it sent.
    assert frames == stats["rx"] + stats.get("skipped", 0) + stats["tx"]
    assert stamps == sorted(stamps) and t_start - 1 <= stamps[0] <= stamps[-1] <= t_end + 1
