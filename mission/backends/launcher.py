"""Starts and stops the processes of a SITL run: zenoh router, world, vehicles.

The router is a zenoh session in this process (router mode on tcp/127.0.0.1,
a free port); the world and each vehicle are child processes, clients of it.
Children die with the launcher even if it is killed outright (Linux
PR_SET_PDEATHSIG), and every exit path (normal end, Ctrl-C, a child's crash,
a failed start) ends with no process and no port left behind.

With a zenoh config for the router (``zenoh_config``, ``uav-hunt run --zenoh-config
DIR/router.json5``: authentication, access control, TLS), each child also gets the client
config of its role found next to it (``protocol.zenoh_session.role_config``: ``DIR/world.json5``,
``DIR/vehicle<sysid>.json5`` or ``DIR/vehicle.json5``), with ``--zenoh-connect`` to the router.
examples/zenoh/secure/ is such a set.
"""

from __future__ import annotations

import ctypes
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from mission.errors import UserError
from mission.scenario import Scenario
from protocol import keys
from protocol.zenoh_session import (
    ZenohConfigError,
    ZenohOptions,
    ZenohUnavailable,
    close_quietly,
    host_router,
    role_config,
)

log = logging.getLogger(__name__)

_PR_SET_PDEATHSIG = 1
STOP_TIMEOUT_S = 5.0


class LaunchError(UserError):
    """A child failed to start or died; the message says which and why.

    A user error while starting (a busy port, a bad option); the MAVLink backend
    turns one raised mid-flight into a :class:`mission.errors.RunFault`.
    """


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


@dataclass
class Child:
    """One process the launcher started: its name, its Popen, where its log goes."""

    name: str
    proc: subprocess.Popen
    log_path: Path
    expected_exit: bool = False
    instance: int | None = None  # a vehicle's PX4 instance (sysid - 1); None for the world
    reported: bool = False  # its exit was handed out by Launcher.newly_exited

    def exit_reason(self) -> str:
        """``"<name> exited (code N): <its error line>"``, or the signal that killed it."""
        rc = self.proc.returncode
        if rc is not None and rc < 0:
            try:
                return f"{self.name} was killed by {signal.Signals(-rc).name}"
            except ValueError:
                return f"{self.name} was killed by signal {-rc}"
        return f"{self.name} exited (code {rc}): {self.error_line() or 'no message'}"

    def error_line(self) -> str:
        """The child's own error message (an 'error:' line) or its last log line."""
        try:
            text = self.log_path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        for line in reversed(text):
            if "error:" in line:
                return line.strip()
        return text[-1].strip() if text else ""


@dataclass
class Launcher:
    """Owns the run's processes. Use as a context manager."""

    log_dir: Path
    arena: str
    speed: float
    python: str = sys.executable
    children: list[Child] = field(default_factory=list)
    # the router's own endpoints instead of 127.0.0.1 (other hosts reach it there) and the
    # routers of other hosts it links to (uav-hunt vehicles --zenoh-listen/--zenoh-connect)
    router_listen: tuple[str, ...] = ()
    router_connect: tuple[str, ...] = ()
    zenoh_config: Path | None = None  # the router's zenoh config; role configs sit next to it
    listen_port: int | None = None  # the router's port on 127.0.0.1 (None: a free one)

    def __post_init__(self) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.router: zenoh.Session | None = None
        self.endpoint: str | None = None
        self._key_dir: Path | None = None  # private (0700), holds the signing key file

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ---- starting -------------------------------------------------------------------------
    def start_router(self, config_file: Path | None = None) -> str:
        """Host the router (from ``config_file``, else ``self.zenoh_config``, if given)."""
        if config_file is not None:
            self.zenoh_config = config_file
        try:
            self.router, self.endpoint = host_router(
                self.listen_port, config_file=self.zenoh_config,
                listen=self.router_listen, connect=self.router_connect,
            )
        except (ZenohConfigError, ZenohUnavailable) as exc:
            raise LaunchError(f"zenoh router: {exc}") from None
        log.info("zenoh router on %s", self.endpoint)
        return self.endpoint

    def zenoh_args(self, role: str | None = None, ident: int | None = None) -> list[str]:
        """A child's zenoh flags: connect to this launcher's router, with the client config
        of its ``role`` (and instance ``ident``) when the router's config has one next to it."""
        if not self.endpoint:
            return []
        config = None
        if role is not None and self.zenoh_config is not None:
            config = role_config(self.zenoh_config, role, ident)
            if config is None:
                log.warning("no zenoh config for %s next to %s: it connects without one",
                            role if ident is None else f"{role} {ident}", self.zenoh_config)
        return ZenohOptions(connect=(self.endpoint,), config_file=config).to_argv()

    def _spawn(self, name: str, args: Sequence[str], instance: int | None = None) -> Child:
        path = self.log_dir / f"{name}.log"
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        with open(path, "wb") as err:
            proc = subprocess.Popen(
                [self.python, *args],
                stdin=subprocess.DEVNULL,
                stdout=err,
                stderr=subprocess.STDOUT,
                env=env,
                preexec_fn=_die_with_parent,
            )
        child = Child(name, proc, path, instance=instance)
        self.children.append(child)
        log.debug("started %s (pid %d)", name, proc.pid)
        return child

    def start_world(self, world: dict) -> Child:
        path = self.log_dir / "world.json"
        path.write_text(json.dumps(world, indent=1))
        return self._spawn(
            "world",
            [
                "-m",
                "world_emulator.process",
                "--arena",
                self.arena,
                "--world-file",
                str(path),
                "--speed",
                str(self.speed),
                "--log-level",
                "INFO",
                *self.zenoh_args(keys.ROLE_WORLD),
            ],
        )

    def _key_file(self, key: bytes) -> Path:
        """The signing key in a file only this user can read, outside the run folder
        (reports get shared; the key must not travel with them), removed by stop()."""
        if self._key_dir is None:
            self._key_dir = Path(tempfile.mkdtemp(prefix="uav-hunt-key-"))
        path = self._key_dir / "signing.key"
        if not path.exists():
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "w") as f:
                f.write(key.hex())
        return path

    def start_vehicle(
        self,
        instance: int,
        home: tuple[float, float],
        params: dict[str, float] | None = None,
        signing_key: bytes | None = None,
        bind: str | None = None,
        remote_host: str | None = None,
    ) -> Child:
        """A vehicle process; ``bind``: the address of its links (default 127.0.0.1),
        ``remote_host``: where they send first (the GCS's host; default 127.0.0.1)."""
        args = [
            "-m",
            "vehicle_emulator",
            "--instance",
            str(instance),
            f"--home={home[0]},{home[1]}",
            "--speed",
            str(self.speed),
            "--arena",
            self.arena,
            "--log-level",
            "INFO",
            *self.zenoh_args(keys.ROLE_VEHICLE, instance + 1),
        ]
        for name, value in (params or {}).items():
            args += ["--param", f"{name}={value}"]
        if signing_key is not None:
            args += ["--signing-key", str(self._key_file(signing_key))]
        if bind is not None:
            args += ["--bind", bind]
        if remote_host is not None:
            args += ["--remote-host", remote_host]
        return self._spawn(f"vehicle{instance}", args, instance)

    # ---- watching -------------------------------------------------------------------------
    def check(self) -> None:
        """Raise LaunchError if any child has exited when it should not have."""
        for child in self.children:
            rc = child.proc.poll()
            if rc is not None and not child.expected_exit:
                raise LaunchError(child.exit_reason())

    def newly_exited(self) -> list[Child]:
        """Children that exited when they should not have, each handed out once."""
        out = []
        for child in self.children:
            if not child.reported and not child.expected_exit and child.proc.poll() is not None:
                child.reported = True
                out.append(child)
        return out

    # ---- stopping -------------------------------------------------------------------------
    def stop(self) -> None:
        for child in self.children:
            child.expected_exit = True
            if child.proc.poll() is None:
                child.proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for child in self.children:
            left = max(deadline - time.monotonic(), 0.1)
            try:
                child.proc.wait(timeout=left)
            except subprocess.TimeoutExpired:
                log.warning("%s did not stop in %.0f s: killing it", child.name, STOP_TIMEOUT_S)
                child.proc.kill()
                child.proc.wait(timeout=5)
        close_quietly(self.router)
        self.router = None
        if self._key_dir is not None:
            shutil.rmtree(self._key_dir, ignore_errors=True)
            self._key_dir = None


def launch(
    scenario: Scenario,
    out_dir: Path,
    *,
    vehicles: bool = True,
    signing_key: bytes | None = None,
    zenoh_config: Path | None = None,
    world: bool = True,
    router_connect: Sequence[str] = (),
    listen_port: int | None = None,
) -> Launcher:
    """Start a scenario's router, world and (unless ``vehicles`` is False) vehicles,
    which sign with ``signing_key`` if given. ``zenoh_config``: the router's zenoh config
    (role configs next to it, see the module doc). ``listen_port``: the router's port on
    127.0.0.1 (``uav-hunt run --zenoh-listen``; a busy one is a LaunchError), else a free one.

    ``world`` False: start no world (it runs elsewhere); ``router_connect``: routers of other
    hosts the router links to.

    Logs go to ``out_dir/logs``; on any failure everything started is stopped again.
    """
    launcher = Launcher(
        out_dir / "logs",
        scenario.arena.name,
        scenario.speed_factor,
        zenoh_config=zenoh_config,
        listen_port=listen_port,
    )
    try:
        launcher.router_connect = tuple(router_connect)
        launcher.start_router()
        if world:
            launcher.start_world(world_dict(scenario))
        if vehicles:
            for i, home in enumerate(scenario.vehicles.homes):
                launcher.start_vehicle(
                    i, home, dict(scenario.vehicles.params), signing_key=signing_key
                )
    except BaseException:
        launcher.stop()
        raise
    return launcher


def world_dict(scenario: Scenario) -> dict:
    """The scenario's world as the world process reads it (``--world-file``)."""
    b = scenario.arena.bounds
    return {
        "bounds": {"lower": list(b.lower), "upper": list(b.upper)},
        "target": dict(scenario.target),
        "obstacles": [dict(o) for o in scenario.obstacles],
    }


__all__ = ["Child", "LaunchError", "Launcher", "launch", "world_dict"]
