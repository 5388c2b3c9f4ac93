"""A picture only the world can write: the shipped secure zenoh config, enforced by zenoh.

The router is hosted the way `uav-hunt run` hosts it (``Launcher.start_router`` with
examples/zenoh/secure/router.json5); the world connects with the flags the launcher gives its
world process. Rogues: no credentials, wrong credentials, and the vehicles' own credentials
used to write a target. Everything on 127.0.0.1.

How "never arrives" is shown without a fixed sleep: after its refused puts, the rogue that
could log in puts something it may write (its truth). One session's messages reach the router
over one link, in order, and the router hands them on in order; so once that fence is seen by
a subscriber, an earlier put that got through would have been seen before it.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import zenoh

from gcs.picture import Picture
from mission.backends.launcher import Launcher
from protocol import keys
from protocol.payloads import TargetSample, VehicleTruth, decode, encode
from protocol.zenoh_session import (
    ZenohUnavailable,
    add_zenoh_arguments,
    close_quietly,
    open_session,
)
from tests.conftest import ROOT

pytestmark = pytest.mark.timeout(120)

SECURE = ROOT / "examples" / "zenoh" / "secure"
ARENA = "acl"
TARGET_ID = "target"
WAIT_S = 5.0


class Recorder:
    """A subscriber's puts (key, payload bytes) and deletes (keys), and an event per
    awaited key."""

    def __init__(self) -> None:
        self.samples: list[tuple[str, bytes]] = []
        self.deleted: list[str] = []
        self._lock = threading.Lock()
        self._events: dict[str, threading.Event] = {}

    def __call__(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        with self._lock:
            if sample.kind == zenoh.SampleKind.DELETE:
                self.deleted.append(key)
            else:
                self.samples.append((key, sample.payload.to_bytes()))
            event = self._events.get(key)
        if event is not None:
            event.set()

    def expect(self, key: str) -> threading.Event:
        with self._lock:
            event = self._events.setdefault(key, threading.Event())
            if any(k == key for k, _ in self.samples):
                event.set()
        return event

    def targets(self) -> list[TargetSample]:
        with self._lock:
            return [decode(p, TargetSample) for k, p in self.samples if "/target/" in k]


def credentials(user: str | None, password: str | None) -> zenoh.Config:
    config = zenoh.Config()
    if user is not None:
        config.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
        config.insert_json5("transport/auth/usrpwd/password", json.dumps(password))
    return config


def client(endpoint: str, config_file: Path | None = None) -> zenoh.Session:
    """A client session opened the way every process opens one (its command-line flags)."""
    parser = argparse.ArgumentParser()
    add_zenoh_arguments(parser)
    argv = ["--zenoh-connect", endpoint]
    if config_file is not None:
        argv += ["--zenoh-config", str(config_file)]
    return open_session(parser.parse_args(argv))


def open_with(endpoint: str, user: str | None, password: str | None) -> zenoh.Session:
    config = credentials(user, password)
    for key, value in (
        ("mode", "client"),
        ("connect/endpoints", [endpoint]),
        ("listen/endpoints", []),
        ("scouting/multicast/enabled", False),
        ("transport/unicast/open_timeout", 3000),
    ):
        config.insert_json5(key, json.dumps(value))
    return open_session(config=config)


def world_argv(launcher: Launcher) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_zenoh_arguments(parser)
    return parser.parse_args(launcher.zenoh_args(keys.ROLE_WORLD))


def truth(sysid: int) -> bytes:
    return encode(VehicleTruth(t=0.0, sysid=sysid, position=(0.0, 0.0, 0.0)))


def hunt_picture_is_the_worlds(config_dir: Path, tmp_path: Path) -> str:
    """The whole check against the router config in ``config_dir``; returns its endpoint."""
    launcher = Launcher(tmp_path / "logs", ARENA, 1.0, zenoh_config=config_dir / "router.json5")
    sessions: list[zenoh.Session] = []
    try:
        endpoint = launcher.start_router()
        assert launcher.router is not None
        gcs = launcher.router  # the GCS's own session: the router itself, in-process
        seen = Recorder()
        sub = gcs.declare_subscriber("hunt/**", seen)
        picture = Picture(gcs, ARENA)

        # the world logs in with what the launcher gives its process
        args = world_argv(launcher)
        assert args.zenoh_config == str(config_dir / "world.json5")
        world = open_session(args)
        sessions.append(world)
        # a client elsewhere (a vehicle) sees the picture too: the router's egress is allowed
        elsewhere = client(endpoint, config_dir / "vehicle.json5")
        sessions.append(elsewhere)
        remote = Recorder()
        remote_sub = elsewhere.declare_subscriber("hunt/**", remote)

        # nobody logs in without the right password
        for user, password in ((None, None), ("world", "not-the-password"),
                               ("intruder", "whatever")):
            with pytest.raises(ZenohUnavailable):
                rogue_session = open_with(endpoint, user, password)
                sessions.append(rogue_session)

        # the world's target arrives, at the GCS's picture and at the remote subscriber
        real = TargetSample(t=1.0, id=TARGET_ID, position=(5.0, 5.0, 2.0))
        world_key = keys.target_key(ARENA, TARGET_ID)
        got_remote = remote.expect(world_key)
        # the world publishes at its rate, as the world process does: a subscriber whose
        # declaration is still on its way gets the next sample
        while not got_remote.wait(0.05):
            world.put(world_key, encode(real))
        world.put(world_key, encode(real))
        assert picture.wait_until(lambda s: s.target(TARGET_ID) is not None, WAIT_S)

        # a vehicle's credentials: allowed to log in and write truth, never a target
        rogue = client(endpoint, config_dir / "vehicle.json5")
        sessions.append(rogue)
        fake = TargetSample(t=2.0, id=TARGET_ID, position=(11.0, 5.0, 2.0))
        rogue.put(world_key, encode(fake))  # the real target's key
        rogue.put(keys.target_key(ARENA, "0rogue"), encode(TargetSample(
            t=2.0, id="0rogue", position=(11.0, 5.0, 2.0))))  # an id that sorts first
        rogue.delete(world_key)
        rogue.put(keys.obstacle_key(ARENA, "wall"), b"{}")
        fence = keys.truth_key(ARENA, 7)
        fenced, fenced_remote = seen.expect(fence), remote.expect(fence)
        rogue.put(fence, truth(7))
        assert fenced.wait(WAIT_S), "the rogue's allowed put (its truth) never arrived"
        assert fenced_remote.wait(WAIT_S)

        snapshot = picture.snapshot()
        assert [v.id for v in snapshot.targets] == [TARGET_ID]
        view = snapshot.target(TARGET_ID)
        assert view is not None and tuple(view.sample.position) == real.position
        assert snapshot.obstacles == ()
        assert {t.position for t in seen.targets()} == {real.position}
        assert not [k for k, _ in seen.samples if "/obstacles/" in k]
        assert seen.deleted == []
        # the remote subscriber: the world's targets only (the fence came through the router
        # to it after the rogue's puts, on one link, in order)
        assert {t.position for t in remote.targets()} == {real.position}
        assert not [k for k, _ in remote.samples if "/obstacles/" in k]
        assert remote.deleted == []

        # a rogue queryable for the obstacles is refused; the GCS's query gets nothing from it
        rogue_q = rogue.declare_queryable(
            keys.obstacles_selector(ARENA),
            lambda q: q.reply(keys.obstacle_key(ARENA, "wall"), b"{}"),
        )
        fence2 = keys.truth_key(ARENA, 8)
        fenced2 = seen.expect(fence2)
        rogue.put(fence2, truth(8))
        assert fenced2.wait(WAIT_S)
        replies = list(gcs.get(keys.obstacles_selector(ARENA), timeout=2.0))
        assert not [r for r in replies if r.ok is not None]
        rogue_q.undeclare()

        # a rogue token claiming to be the world is refused; the world's own is seen
        world_token = world.liveliness().declare_token(keys.alive_key(ARENA, "world", 0))
        rogue_token = rogue.liveliness().declare_token(keys.alive_key(ARENA, "world", 1))
        assert picture.wait_until(lambda s: s.world_alive, WAIT_S)
        alive = [str(r.ok.key_expr) for r in gcs.liveliness().get(
            keys.alive_selector(ARENA, "world"), timeout=2.0) if r.ok is not None]
        assert alive == [keys.alive_key(ARENA, "world", 0)]
        rogue_token.undeclare()
        world_token.undeclare()

        picture.close()
        sub.undeclare()
        remote_sub.undeclare()
        return endpoint
    finally:
        for s in sessions:
            close_quietly(s)
        launcher.stop()


def test_shipped_config_lets_only_the_world_write_the_picture(tmp_path):
    endpoint = hunt_picture_is_the_worlds(SECURE, tmp_path)
    assert endpoint.startswith("tcp/127.0.0.1:")


def _certificates(folder: Path) -> None:
    """A throwaway CA and a router certificate for 127.0.0.1 (openssl, ~0.1 s)."""
    def ssl(*args: str) -> None:
        subprocess.run(["openssl", *args], cwd=folder, check=True, capture_output=True)

    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes"]
    ssl("req", "-x509", *ec, "-days", "1", "-subj", "/CN=uav-hunt test CA",
        "-keyout", "ca.key.pem", "-out", "ca.pem")
    ssl("req", *ec, "-subj", "/CN=router", "-keyout", "router.key.pem", "-out", "router.csr")
    (folder / "ext.cnf").write_text("subjectAltName=IP:127.0.0.1\nbasicConstraints=CA:FALSE\n")
    ssl("x509", "-req", "-in", "router.csr", "-CA", "ca.pem", "-CAkey", "ca.key.pem",
        "-CAcreateserial", "-days", "1", "-extfile", "ext.cnf", "-out", "router.pem")


_ROUTER_TLS = (
    'transport: {\n    link: { protocols: ["tls"], tls: { listen_certificate: "router.pem", '
    'listen_private_key: "router.key.pem" } },'
)
_CLIENT_TLS = 'transport: {\n    link: { tls: { root_ca_certificate: "ca.pem" } },'


def _tls_copy(tmp_path: Path) -> Path:
    """The shipped secure config with the README's TLS recipe applied: the router on
    tls/127.0.0.1 only (no plain tcp), the clients trusting its CA (relative paths)."""
    conf = tmp_path / "secure"
    shutil.copytree(SECURE, conf)
    _certificates(conf)
    router = conf / "router.json5"
    text = router.read_text().replace('"tcp/127.0.0.1:7447"', '"tls/127.0.0.1:7447"')
    router.write_text(text.replace("transport: {", _ROUTER_TLS, 1))
    for role in ("world", "vehicle", "gcs"):
        path = conf / f"{role}.json5"
        path.write_text(path.read_text().replace("transport: {", _CLIENT_TLS, 1))
    return conf


needs_openssl = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")


@needs_openssl
def test_the_same_over_tls(tmp_path):
    endpoint = hunt_picture_is_the_worlds(_tls_copy(tmp_path), tmp_path)
    assert endpoint.startswith("tls/127.0.0.1:")


@needs_openssl
def test_tls_refuses_a_client_that_does_not_trust_the_router(tmp_path):
    conf = _tls_copy(tmp_path)
    (conf / "world.json5").write_text((conf / "world.json5").read_text().replace(
        'root_ca_certificate: "ca.pem"', 'root_ca_certificate: "router.pem"'))
    launcher = Launcher(tmp_path / "logs", ARENA, 1.0, zenoh_config=conf / "router.json5")
    try:
        endpoint = launcher.start_router()
        # the right password, but a CA that did not sign the router's certificate: no session
        with pytest.raises(ZenohUnavailable):
            close_quietly(client(endpoint, conf / "world.json5"))
        # nor over plain tcp to the same port, with a client that would trust it
        with pytest.raises(ZenohUnavailable):
            close_quietly(client(endpoint.replace("tls/", "tcp/"), conf / "vehicle.json5"))
        close_quietly(client(endpoint, conf / "vehicle.json5"))  # the control: this one opens
    finally:
        launcher.stop()


def test_run_fig5_with_the_secure_config(tmp_path):
    """`uav-hunt run fig5 --zenoh-config .../router.json5`: world and vehicles log in with
    their role configs, the hunt captures (which it cannot without the world's target) and
    every vehicle's truth arrives (the report's per-vehicle truth)."""
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "mission", "run", "fig5", "--out", str(out), "--no-plots",
         "--json", "--zenoh-config", str(SECURE / "router.json5")],
        cwd=ROOT, capture_output=True, text=True, timeout=110,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    report = json.loads(r.stdout)
    assert report["captured"] and report["collisions"] == 0
    logs = out / "logs"
    for log in sorted(logs.glob("*.log")):
        text = log.read_text(errors="replace")
        assert "zenoh unavailable" not in text, (log.name, text[-2000:])
