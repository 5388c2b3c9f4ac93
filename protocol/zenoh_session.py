"""Opening zenoh sessions, the same way in every process.

Command line (``add_zenoh_arguments``)::

    --zenoh-connect ENDPOINT   repeatable; e.g. tcp/127.0.0.1:7447
    --zenoh-listen ENDPOINT    repeatable
    --zenoh-config FILE        a zenoh JSON5 (or .json/.yaml) configuration file

The embedded default needs nothing installed: the mission launcher hosts a router-mode session
on tcp/127.0.0.1 (``host_router``: a free port) and passes ``--zenoh-connect`` with that
endpoint to its children, which open client sessions. Several hosts later = the same flags
pointing at zenoh routers.

Mode, unless the config file or the caller says otherwise: ``client`` when only connect
endpoints are given; ``peer`` when listen endpoints are given; with no flag at all a client of
``DEFAULT_ENDPOINT`` (tcp/127.0.0.1:7447, zenohd's default port, on loopback).

What is always filled in when the config file leaves it unset, so that nothing leaves the
endpoints named explicitly: multicast scouting off, gossip off, listen endpoints exactly the
given ones (none by default; zenoh would otherwise listen on every interface), and a bounded
handshake timeout. A client that cannot reach its router fails to open: at once when the
port refuses, within that timeout (3 s) when something accepts and never answers;
``open_session`` turns that into ``ZenohUnavailable``, which a caller can catch and log once.
Once open, a client reconnects by itself when its router comes back.

Relative file paths inside a config file (the user/password dictionary, TLS certificates and
keys, public-key files: ``PATH_KEYS``) are resolved against the directory of that file, so a
configuration works from any working directory.

A router that ``host_router`` opens from a config file listens on 127.0.0.1 at a free port, with
the protocol of the file's first listen endpoint (``tls/...`` for a TLS router; ``tcp``
otherwise). Its children find their own client configs next to it (``role_config``): for a
router config ``DIR/router.json5``, the world uses ``DIR/world.json5`` and vehicle N uses
``DIR/vehicleN.json5``, else ``DIR/vehicle.json5`` (examples/zenoh/secure/ ships such a set).

Sessions must be closed (a process may hang at exit otherwise): use ``session_scope`` or
``close_quietly``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import socket
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import zenoh

log = logging.getLogger(__name__)

LOOPBACK = "127.0.0.1"
DEFAULT_ENDPOINT = f"tcp/{LOOPBACK}:7447"
DEFAULT_CONNECT_TIMEOUT_S = 3.0


# Config keys whose values are file paths: relative ones are resolved against the config file.
PATH_KEYS = (
    "transport/auth/usrpwd/dictionary_file",
    "transport/auth/pubkey/public_key_file",
    "transport/auth/pubkey/private_key_file",
    "transport/auth/pubkey/known_keys_file",
    "transport/link/tls/root_ca_certificate",
    "transport/link/tls/listen_private_key",
    "transport/link/tls/listen_certificate",
    "transport/link/tls/connect_private_key",
    "transport/link/tls/connect_certificate",
)


class ZenohUnavailable(RuntimeError):
    """zenoh could not be opened (router unreachable, port in use, ...)."""


class ZenohConfigError(ValueError):
    """A zenoh configuration (file or endpoint) that cannot be used; the message names it."""


@dataclass(frozen=True)
class ZenohOptions:
    """How to open a session: what the command-line flags say."""

    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    config_file: Path | None = None
    mode: str | None = None  # "client", "peer", "router"; None: inferred (see module doc)
    connect_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> ZenohOptions:
        config = getattr(args, "zenoh_config", None)
        return cls(
            connect=tuple(getattr(args, "zenoh_connect", None) or ()),
            listen=tuple(getattr(args, "zenoh_listen", None) or ()),
            config_file=Path(config) if config else None,
        )

    def to_argv(self) -> list[str]:
        """The flags that reproduce these options in a child process."""
        argv: list[str] = []
        for endpoint in self.connect:
            argv += ["--zenoh-connect", endpoint]
        for endpoint in self.listen:
            argv += ["--zenoh-listen", endpoint]
        if self.config_file is not None:
            argv += ["--zenoh-config", str(self.config_file)]
        return argv


def add_zenoh_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the shared zenoh flags to a command line."""
    group = parser.add_argument_group("zenoh")
    group.add_argument(
        "--zenoh-connect",
        action="append",
        metavar="ENDPOINT",
        default=[],
        help=f"zenoh endpoint to connect to (repeatable; default {DEFAULT_ENDPOINT})",
    )
    group.add_argument(
        "--zenoh-listen",
        action="append",
        metavar="ENDPOINT",
        default=[],
        help="zenoh endpoint to listen on (repeatable; default: none)",
    )
    group.add_argument(
        "--zenoh-config",
        metavar="FILE",
        default=None,
        help="zenoh configuration file (JSON5); the flags above override its endpoints",
    )


def _check_endpoint(endpoint: str) -> str:
    if not isinstance(endpoint, str) or "/" not in endpoint or not endpoint.split("/", 1)[1]:
        raise ZenohConfigError(f"zenoh endpoint {endpoint!r}: expected PROTO/ADDRESS:PORT")
    return endpoint


def _unset(config: zenoh.Config, key: str) -> bool:
    try:
        return json.loads(config.get_json(key)) is None
    except (zenoh.ZError, ValueError):
        return True


def _resolve_paths(config: zenoh.Config, file: Path) -> None:
    """Make the relative file paths of a config (``PATH_KEYS``) relative to its file."""
    base = file.resolve().parent
    for key in PATH_KEYS:
        try:
            value = json.loads(config.get_json(key))
        except (zenoh.ZError, ValueError):
            continue
        if isinstance(value, str) and value and not Path(value).is_absolute():
            config.insert_json5(key, json.dumps(str(base / value)))


def build_config(
    options: ZenohOptions | argparse.Namespace | None = None,
    *,
    connect: Sequence[str] | None = None,
    listen: Sequence[str] | None = None,
    config_file: str | Path | None = None,
    mode: str | None = None,
) -> zenoh.Config:
    """A zenoh.Config from options (or parsed args) and/or explicit values (which win)."""
    if isinstance(options, argparse.Namespace):
        options = ZenohOptions.from_args(options)
    options = options or ZenohOptions()
    connect_eps = tuple(connect) if connect is not None else options.connect
    listen_eps = tuple(listen) if listen is not None else options.listen
    file = Path(config_file) if config_file is not None else options.config_file
    mode = mode or options.mode
    for endpoint in (*connect_eps, *listen_eps):
        _check_endpoint(endpoint)

    if file is not None:
        if not file.is_file():
            raise ZenohConfigError(f"zenoh config {file}: no such file")
        try:
            config = zenoh.Config.from_file(str(file))
        except zenoh.ZError as exc:
            first = str(exc).strip().split(" at /")[0]
            raise ZenohConfigError(f"zenoh config {file}: {first}") from None
        _resolve_paths(config, file)
    else:
        config = zenoh.Config()

    file_mode = None if _unset(config, "mode") else json.loads(config.get_json("mode"))
    if mode is None:
        if file_mode is not None:
            mode = file_mode
        elif listen_eps:
            mode = "peer"
        else:
            mode = "client"
    if mode not in ("client", "peer", "router"):
        raise ZenohConfigError(f"zenoh mode {mode!r}: expected client, peer or router")
    if mode == "client" and not connect_eps and file is None:
        connect_eps = (DEFAULT_ENDPOINT,)

    try:
        config.insert_json5("mode", json.dumps(mode))
        if connect_eps:
            config.insert_json5("connect/endpoints", json.dumps(list(connect_eps)))
        if listen_eps:
            config.insert_json5("listen/endpoints", json.dumps(list(listen_eps)))
        elif config.get_json("listen/endpoints") == zenoh.Config().get_json("listen/endpoints"):
            # zenoh's built-in per-mode default listens on every interface: listen on none
            config.insert_json5("listen/endpoints", "[]")
        if _unset(config, "scouting/multicast/enabled"):
            config.insert_json5("scouting/multicast/enabled", "false")
        if _unset(config, "scouting/gossip/enabled"):
            config.insert_json5("scouting/gossip/enabled", "false")
        key = "transport/unicast/open_timeout"
        if config.get_json(key) == zenoh.Config().get_json(key):
            # a refused connection fails at once; this bounds a handshake that never answers
            timeout_ms = max(1, round(options.connect_timeout_s * 1000))
            config.insert_json5(key, str(timeout_ms))
    except zenoh.ZError as exc:
        where = f"zenoh config {file}" if file is not None else "zenoh options"
        raise ZenohConfigError(f"{where}: {str(exc).split(' at /')[0]}") from None
    return config


def open_session(
    options: ZenohOptions | argparse.Namespace | None = None,
    *,
    connect: Sequence[str] | None = None,
    listen: Sequence[str] | None = None,
    config_file: str | Path | None = None,
    mode: str | None = None,
    config: zenoh.Config | None = None,
) -> zenoh.Session:
    """Open a session; raises ZenohUnavailable (bounded in time) or ZenohConfigError.

    ``config`` bypasses build_config; otherwise the arguments are those of build_config.
    """
    if config is None:
        config = build_config(
            options, connect=connect, listen=listen, config_file=config_file, mode=mode
        )
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        reason = str(exc).split(" at /")[0].strip()
        try:
            mode_used = json.loads(config.get_json("mode")) or "peer"
            endpoints = json.loads(config.get_json("connect/endpoints"))
        except (zenoh.ZError, ValueError):
            mode_used, endpoints = "?", "?"
        raise ZenohUnavailable(
            f"zenoh {mode_used} session did not open (connect {endpoints}): {reason}"
        ) from None


def free_tcp_port(host: str = LOOPBACK) -> int:
    """A TCP port that was free on ``host`` a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _listen_protocol(config_file: Path | None) -> str:
    """The protocol of a config file's first listen endpoint (``tcp`` when it names none)."""
    if config_file is None:
        return "tcp"
    config = build_config(config_file=config_file, mode="router")
    try:
        endpoints = json.loads(config.get_json("listen/endpoints"))
    except (zenoh.ZError, ValueError):
        endpoints = None
    if isinstance(endpoints, dict):  # per-mode lists: {"router": [...], ...}
        endpoints = endpoints.get("router")
    if isinstance(endpoints, list) and endpoints and isinstance(endpoints[0], str):
        return endpoints[0].split("/", 1)[0]
    return "tcp"


def host_router(
    port: int | None = None,
    *,
    attempts: int = 5,
    config_file: str | Path | None = None,
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
) -> tuple[zenoh.Session, str]:
    """Open a router-mode session listening on PROTO/127.0.0.1:PORT (a free port when None).

    ``listen``: the router's endpoints instead (e.g. ``tcp/10.0.0.5:7447`` for other hosts;
    the first is the one returned, for children on this host). ``connect``: other routers
    this one links to (vehicles on one host, GCS on another: each host's router, linked;
    zenoh routes between them and retries a router that is not up yet).

    PROTO is ``tcp``, or the protocol of the first listen endpoint of ``config_file`` (a zenoh
    config for the router: authentication, access control, TLS; its listen endpoints are
    replaced by this one, its connect endpoints kept). Returns the session and the endpoint
    children connect to. Raises ZenohUnavailable when the port cannot be bound,
    ZenohConfigError for a bad config file.
    """
    file = Path(config_file) if config_file is not None else None
    if listen:
        session = open_session(
            mode="router", listen=list(listen), connect=list(connect), config_file=file
        )
        log.info("zenoh router listening on %s, linked to %s", ", ".join(listen),
                 ", ".join(connect) or "no other router")
        return session, listen[0]
    protocol = _listen_protocol(file)
    last: ZenohUnavailable | None = None
    for _ in range(attempts if port is None else 1):
        chosen = free_tcp_port() if port is None else port
        endpoint = f"{protocol}/{LOOPBACK}:{chosen}"
        try:
            session = open_session(
                mode="router", listen=[endpoint], connect=list(connect), config_file=file
            )
        except ZenohUnavailable as exc:  # lost the race for the port: pick another one
            last = exc
            continue
        log.info("zenoh router listening on %s", endpoint)
        return session, endpoint
    assert last is not None
    raise last


def role_config(router_config: str | Path, role: str, ident: int | None = None) -> Path | None:
    """The client config of ``role`` (instance ``ident``) next to a router config, if any.

    ``DIR/<role><ident>.json5`` when it exists, else ``DIR/<role>.json5``, else None (the
    child then gets only the router's endpoint).
    """
    folder = Path(router_config).parent
    names = ([f"{role}{ident}.json5"] if ident is not None else []) + [f"{role}.json5"]
    for name in names:
        if (folder / name).is_file():
            return folder / name
    return None


class _Declared(Protocol):
    def undeclare(self) -> None: ...


def undeclare_quietly(entities: Iterable[_Declared | None]) -> None:
    """Undeclare publishers, subscribers, queryables and tokens, never raising (the session
    may be closed already); None entries are skipped."""
    for entity in entities:
        if entity is None:
            continue
        try:
            entity.undeclare()
        except Exception:  # noqa: BLE001 - closing must not mask the real error
            log.debug("undeclaring failed", exc_info=True)


def close_quietly(session: zenoh.Session | None) -> None:
    """Close a session, never raising (for finally blocks and atexit)."""
    if session is None:
        return
    try:
        if not session.is_closed():
            session.close()  # type: ignore[no-untyped-call]  # zenoh's stub leaves close() unannotated
    except Exception:  # noqa: BLE001 - closing must not mask the real error
        log.debug("closing the zenoh session failed", exc_info=True)


@contextlib.contextmanager
def session_scope(
    options: ZenohOptions | argparse.Namespace | None = None,
    *,
    connect: Sequence[str] | None = None,
    listen: Sequence[str] | None = None,
    config_file: str | Path | None = None,
    mode: str | None = None,
) -> Iterator[zenoh.Session]:
    """``with session_scope(args) as session:`` opens a session and always closes it."""
    session = open_session(
        options, connect=connect, listen=listen, config_file=config_file, mode=mode
    )
    try:
        yield session
    finally:
        close_quietly(session)


class RejectLog:
    """Counts rejected payloads and warns about them without flooding the log.

    The first reject on a key is a warning; later ones on the same key are warnings at most
    every ``interval_s`` wall seconds (with the count since), debug otherwise. Thread-safe
    enough for zenoh callbacks (counters under the GIL; a lost increment is harmless).
    """

    def __init__(self, logger: logging.Logger, interval_s: float = 5.0) -> None:
        self._log = logger
        self._interval_s = interval_s
        self._last_warned: dict[str, float] = {}
        self._since: dict[str, int] = {}
        self.count = 0

    def reject(self, key: str, reason: object) -> None:
        self.count += 1
        now = time.monotonic()
        last = self._last_warned.get(key)
        self._since[key] = self._since.get(key, 0) + 1
        if last is None or now - last >= self._interval_s:
            n = self._since.pop(key)
            more = f" ({n} rejected since the last warning)" if last is not None else ""
            self._log.warning("ignoring payload on %s: %s%s", key, reason, more)
            self._last_warned[key] = now
        else:
            self._log.debug("ignoring payload on %s: %s", key, reason)
