"""How a zenoh config file merges with the command-line flags, and where role configs are."""

from __future__ import annotations

import json

from protocol.zenoh_session import build_config, role_config
from tests.conftest import ROOT

SECURE = ROOT / "examples" / "zenoh" / "secure"


def value(config, key):
    return json.loads(config.get_json(key))


def test_a_role_config_with_the_launchers_connect_flag():
    config = build_config(connect=["tcp/127.0.0.1:40001"], config_file=SECURE / "world.json5")
    assert value(config, "mode") == "client"
    assert value(config, "connect/endpoints") == ["tcp/127.0.0.1:40001"]
    assert value(config, "listen/endpoints") == []
    assert value(config, "scouting/multicast/enabled") is False
    assert value(config, "transport/auth/usrpwd/user") == "world"


def test_the_router_config_listens_where_the_launcher_says():
    config = build_config(mode="router", listen=["tcp/127.0.0.1:40002"], connect=[],
                          config_file=SECURE / "router.json5")
    assert value(config, "mode") == "router"
    assert value(config, "listen/endpoints") == ["tcp/127.0.0.1:40002"]
    assert value(config, "access_control/enabled") is True
    assert value(config, "access_control/default_permission") == "deny"


def test_relative_paths_are_relative_to_the_config_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # anywhere but the config's folder
    config = build_config(config_file=SECURE / "router.json5", mode="router")
    assert value(config, "transport/auth/usrpwd/dictionary_file") == str(SECURE / "users.txt")
    (tmp_path / "c.json5").write_text(
        '{mode: "client", transport: {link: {tls: {root_ca_certificate: "/abs/ca.pem",'
        ' connect_certificate: "certs/me.pem"}}}}'
    )
    config = build_config(config_file="c.json5", connect=["tls/127.0.0.1:1"])
    assert value(config, "transport/link/tls/root_ca_certificate") == "/abs/ca.pem"
    assert value(config, "transport/link/tls/connect_certificate") == str(
        tmp_path / "certs" / "me.pem")


def test_role_configs_next_to_the_router_config(tmp_path):
    router = tmp_path / "router.json5"
    router.write_text("{}")
    assert role_config(router, "world") is None
    (tmp_path / "world.json5").write_text("{}")
    (tmp_path / "vehicle.json5").write_text("{}")
    (tmp_path / "vehicle2.json5").write_text("{}")
    assert role_config(router, "world") == tmp_path / "world.json5"
    assert role_config(router, "vehicle", 1) == tmp_path / "vehicle.json5"
    assert role_config(router, "vehicle", 2) == tmp_path / "vehicle2.json5"


def test_the_shipped_example_has_a_config_per_role():
    for role in ("world", "vehicle", "gcs"):
        path = role_config(SECURE / "router.json5", role, 1)
        assert path is not None
        config = build_config(config_file=path, connect=["tcp/127.0.0.1:1"])
        assert value(config, "transport/auth/usrpwd/user") == role
        users = (SECURE / "users.txt").read_text().split()
        assert f"{role}:{value(config, 'transport/auth/usrpwd/password')}" in users
