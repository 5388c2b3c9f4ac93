"""The mission's one error family; the command line catches :class:`MissionError`.

Each error carries the process exit code the command line ends with and a
one-line message for people:

- :class:`UserError` (exit 2): something the user can fix before flying: a bad
  scenario file, an unknown strategy, a busy port, a process that cannot start.
- :class:`VehicleFault` (exit 3): a vehicle refused or did not do what the
  mission needed (arming refused, start point not reached); the run ended on
  it. The message names the vehicle and why.
- :class:`RunFault` (exit 3): the run was ended by a fault: a part of it died
  while flying (a vehicle or world process exited).
"""

from __future__ import annotations


class MissionError(Exception):
    """Base of every error the mission raises on purpose."""

    exit_code = 1


class UserError(MissionError, ValueError):
    """Something to fix before flying; exit code 2."""

    exit_code = 2


class VehicleFault(MissionError):
    """A vehicle did not do what the mission needed; exit code 3 when it ends the run."""

    exit_code = 3

    def __init__(self, sysid: int | None, reason: str) -> None:
        super().__init__(f"vehicle {sysid}: {reason}" if sysid is not None else reason)
        self.sysid = sysid
        self.reason = reason


class RunFault(MissionError):
    """A process of the run died while flying; exit code 3."""

    exit_code = 3


__all__ = ["MissionError", "RunFault", "UserError", "VehicleFault"]
