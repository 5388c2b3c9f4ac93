"""MAVProxy, a GCS nobody here wrote, flies the emulated vehicle on its GCS link (14550).

MAVProxy reads commands from its stdin like a user typing at its prompt; the test watches
the vehicle on its offboard link with pymavlink.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

from protocol.mavlink import mavlink
from protocol.px4 import FlightMode
from tests.mavclient import MavClient

M = mavlink
pytestmark = pytest.mark.timeout(120)


class MavProxy:
    def __init__(self, tmp_path) -> None:
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "MAVProxy.mavproxy",
                "--master=udpin:127.0.0.1:14550",
                f"--state-basedir={tmp_path}",
                "--default-modules=param,arm,mode,cmdlong,misc",
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
        )
        self.lines: list[str] = []
        self._cv = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            with self._cv:
                self.lines.append(line.rstrip())
                self._cv.notify_all()

    def expect(self, text: str, timeout: float = 20.0) -> str:
        deadline = time.monotonic() + timeout
        with self._cv:
            while True:
                for line in self.lines:
                    if text in line:
                        return line
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"MAVProxy never said {text!r}: {self.lines[-20:]}")
                self._cv.wait(left)

    def type(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def test_mavproxy_params_arm_takeoff_land(processes, tmp_path):
    processes.vehicle(0, speed=2.0)
    vehicle = MavClient(14540, sysid=1)
    mp = MavProxy(tmp_path)
    try:
        mp.expect("Detected vehicle 1:1")
        count = int(mp.expect("Received ").split()[1])  # "Received 68 parameters"
        assert count >= 60
        mp.expect("Mode LOITER")  # PX4's Hold, decoded from the custom mode
        mp.type("param set MIS_TAKEOFF_ALT 4")
        # MAVProxy's PARAM_SET is answered with PARAM_VALUE on both links: see it arrive.
        pv = vehicle.wait("PARAM_VALUE", 10, lambda p: p.param_id == "MIS_TAKEOFF_ALT")
        assert pv.param_value == pytest.approx(4.0)
        mp.type("arm throttle")
        mp.expect("COMPONENT_ARM_DISARM: ACCEPTED")
        mp.type("takeoff 492")  # PX4 takes NAV_TAKEOFF altitude AMSL: home 488 m + 4 m
        mp.expect("NAV_TAKEOFF: ACCEPTED")
        vehicle.wait("HEARTBEAT", 20, lambda h: h.custom_mode == FlightMode.TAKEOFF)
        vehicle.wait("HEARTBEAT", 30, lambda h: h.custom_mode == FlightMode.HOLD)
        mp.expect("Mode TAKEOFF")
        start = vehicle.boot_s()
        vehicle.wait("ATTITUDE", 20, lambda m: m.time_boot_ms / 1000 > start + 3.0)
        lp = vehicle.wait("LOCAL_POSITION_NED", 5)
        assert -lp.z == pytest.approx(4.0, abs=0.3)
        # MAVProxy 1.8.75's "mode LAND" hands pymavlink's PX4 mode tuple (base 29, main 4,
        # sub 6) to set_mode() as if it were a number: packing DO_SET_MODE fails in the
        # client and nothing is sent, whatever the vehicle (PX4 SITL alike).
        mp.type("mode LAND")
        mp.expect("ERROR in command ['LAND']: required argument is not a float")
        t0 = vehicle.boot_s()
        vehicle.wait("ATTITUDE", 10, lambda m: m.time_boot_ms / 1000 > t0 + 1.0)
        assert vehicle.wait("HEARTBEAT", 5).custom_mode == FlightMode.HOLD
        # The same tuple spelled out as DO_SET_MODE, as PX4 takes it.
        mp.type("long DO_SET_MODE 29 4 6")
        mp.expect("DO_SET_MODE: ACCEPTED")
        vehicle.wait("HEARTBEAT", 20, lambda h: h.custom_mode == FlightMode.LAND)
        vehicle.wait("HEARTBEAT", 60, lambda h: not h.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        mp.expect("DISARMED")
    finally:
        mp.close()
        vehicle.close()
