"""Connection strings: ``udpin://host:port`` (listen) and ``udpout://host:port`` (send first).

PX4 SITL convention: vehicle instance i (sysid i+1) sends its offboard/API link
to 127.0.0.1:14540+i, so the ground station listens on ``udpin://HOST:14540+i``.
HOST defaults to 127.0.0.1 (vehicles on this machine). Use ``0.0.0.0`` only for
vehicles on other machines (it accepts datagrams from any interface).

``udpout://host:port`` sends to a vehicle's own port (PX4 SITL: 14580+i) from an
ephemeral local port; the vehicle answers the address it last heard from.

Instance 10's offboard port is 14550, where every vehicle's GCS link also
sends; the fleet therefore drops frames from any system but the expected one.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

from protocol.px4 import OFFBOARD_REMOTE_PORT

Mode = Literal["udpin", "udpout"]
MAX_INSTANCE = 249  # sysid 1..250


@dataclass(frozen=True)
class ConnectionSpec:
    """A parsed connection string: ``udpin`` or ``udpout``, host and port."""

    mode: Mode
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.mode}://{self.host}:{self.port}"


def parse_connection(text: str | ConnectionSpec) -> ConnectionSpec:
    """``udpin://host:port`` or ``udpout://host:port`` (``udpin:host:port`` also accepted)."""
    if isinstance(text, ConnectionSpec):
        return text
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, sep, rest = text.partition(":")
    if scheme not in ("udpin", "udpout"):
        raise ValueError(f"connection {text!r}: scheme must be udpin:// or udpout://")
    host, sep, port_text = rest.rpartition(":")
    if not sep or not host:
        raise ValueError(f"connection {text!r}: expected {scheme}://host:port")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"connection {text!r}: port {port_text!r} is not a number") from None
    if not 1 <= port <= 65535:
        raise ValueError(f"connection {text!r}: port {port} outside 1..65535")
    if scheme == "udpout" and host == "0.0.0.0":
        raise ValueError(f"connection {text!r}: udpout needs the vehicle's address")
    return ConnectionSpec(scheme, host, port)  # type: ignore[arg-type]


def sitl_connection(instance: int, host: str = "127.0.0.1") -> ConnectionSpec:
    """Where to listen for PX4 SITL instance ``instance`` (its sysid is instance + 1)."""
    if not 0 <= instance <= MAX_INSTANCE:
        raise ValueError(f"instance {instance} outside 0..{MAX_INSTANCE}")
    return ConnectionSpec("udpin", host, OFFBOARD_REMOTE_PORT + instance)


def sitl_connections(
    instances: Iterable[int], host: str = "127.0.0.1"
) -> dict[int, ConnectionSpec]:
    """sysid -> connection for the given SITL instances."""
    return {i + 1: sitl_connection(i, host) for i in instances}
