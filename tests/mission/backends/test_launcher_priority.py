"""The run's children run nicer than the GCS, so a short CPU delays the simulation, not
the set-points (mission.backends.launcher.CHILD_NICE)."""

import os

from mission.backends.launcher import CHILD_NICE, Launcher


def _niceness(pid: int) -> int:
    return os.getpriority(os.PRIO_PROCESS, pid)


def test_children_run_nicer_than_the_launcher_and_stop_with_it(tmp_path):
    assert CHILD_NICE == 5
    own = _niceness(0)
    with Launcher(tmp_path, "test", 1.0) as launcher:
        child = launcher._spawn("sleeper", ["-c", "import time; time.sleep(60)"])
        assert _niceness(child.proc.pid) == min(own + CHILD_NICE, 19)
        plain = Launcher(tmp_path / "plain", "test", 1.0, child_nice=0)
        other = plain._spawn("sleeper", ["-c", "import time; time.sleep(60)"])
        assert _niceness(other.proc.pid) == own
        plain.stop()
    # stopped with the launcher (it waits for them): nothing left running
    assert child.proc.wait(timeout=5.0) is not None and other.proc.wait(timeout=5.0) is not None
