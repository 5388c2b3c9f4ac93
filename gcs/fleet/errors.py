"""The exceptions a Fleet raises, each naming the vehicle it concerns."""

from __future__ import annotations

from .enums import MavResult, command_name


class FleetError(Exception):
    """Base of every error the fleet raises."""


class EndpointError(FleetError):
    """A UDP endpoint could not be opened (address in use, bad host)."""


class NotReady(FleetError):
    """The vehicle lacks what the call needs (link, local frame, home, setpoint stream)."""

    def __init__(self, sysid: int, what: str) -> None:
        super().__init__(f"vehicle {sysid}: {what}")
        self.sysid = sysid


class CommandError(FleetError):
    """A command was refused (result is the MavResult) or never acknowledged (result None)."""

    def __init__(self, sysid: int, command: int, result: int | None, detail: str = "") -> None:
        self.sysid = sysid
        self.command = command
        self.result = MavResult(result) if result is not None else None
        outcome = self.result.name if self.result is not None else "no COMMAND_ACK"
        text = f"vehicle {sysid}: {command_name(command)} -> {outcome}"
        super().__init__(f"{text} ({detail})" if detail else text)


class CommandTimeout(CommandError):
    """No COMMAND_ACK after every try."""

    def __init__(self, sysid: int, command: int, tries: int, timeout_s: float) -> None:
        super().__init__(sysid, command, None, f"{tries} tries x {timeout_s:g} s")


class ParamError(FleetError):
    """A parameter could not be read, or the vehicle did not store the value that was set."""

    def __init__(self, sysid: int, name: str, reason: str) -> None:
        super().__init__(f"vehicle {sysid}: parameter {name}: {reason}")
        self.sysid = sysid
        self.name = name


class WaitTimeout(FleetError, TimeoutError):
    """A wait helper's condition did not come true in time."""

    def __init__(self, sysid: int, what: str, timeout_s: float, last: str) -> None:
        super().__init__(f"vehicle {sysid}: not {what} within {timeout_s:g} s (last: {last})")
        self.sysid = sysid
