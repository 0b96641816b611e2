"""The access control generated from a scenario, applied by zenoh itself on loopback TLS.

A zenoh router session with the generated ``access_control`` and TLS with mutual
authentication stands for the coordinator; clients holding the certificates of
``bridge.security.certs`` put where they may and where they may not, and a subscriber in
the router's own session sees which puts zenoh let through.
"""

from __future__ import annotations

import json
import time

import pytest
import zenoh

from bridge.connection import ConnectionOptions, free_loopback_endpoint, open_session
from bridge.schemas.clock import encode_done, encode_messages
from bridge.security.acl import access_control
from bridge.security.certs import init_certs
from bridge.security.declared import DoneKeys, declared_keys
from bridge.scenario import load

DECLARED = {"quad1": (("state/quad1", "mocap/quad1", "mav/1/out"), ("mav/1/in",)),
            "lift": (("mav/1/in",), ("mocap/quad1", "mav/1/out"))}


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("certs") / "certs"
    init_certs(folder, list(DECLARED))
    return folder


def _rules_of(acl: dict, name: str) -> dict[str, list[str]]:
    """message -> keys allowed on ingress to the subject of common name ``name``."""
    subject = next(s["id"] for s in acl["subjects"] if s.get("cert_common_names") == [name])
    ids = {r for p in acl["policies"] if subject in p["subjects"] for r in p["rules"]}
    allowed: dict[str, list[str]] = {}
    for rule in acl["rules"]:
        if rule["id"] in ids and rule["flows"] == ["ingress"]:
            for message in rule["messages"]:
                allowed.setdefault(message, []).extend(rule["key_exprs"])
    return allowed


def test_lift_scenario_declarations_are_read_from_the_participants():
    assert declared_keys(load("lift")) == {
        "quad1": (("state/quad1", "mocap/quad1", "mav/1/out", "mav/1/udp/peers"), ("mav/1/in", "mav/1/in/udp")),
        "lift": (("mav/1/in", "mission/lift/state"), ("mocap/quad1", "mav/1/out")),
    }


def test_rules_give_each_participant_its_own_keys_only():
    acl = access_control(DECLARED, "r1")
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    lift, quad1 = _rules_of(acl, "lift"), _rules_of(acl, "quad1")
    assert sorted(lift["put"]) == ["sg/r1/clock/done/lift", "sg/r1/mav/1/in"]
    assert "sg/r1/mav/1/in" not in quad1["put"] and "sg/r1/clock/done/lift" not in quad1["put"]
    assert lift["query"] == ["sg/r1/clock/join/lift"]
    assert lift["liveliness_token"] == ["sg/r1/alive/lift"]
    coordinator = _rules_of(acl, "coordinator")
    assert coordinator["put"] == ["sg/r1/clock/tick"]
    assert all("sg/r1/clock/tick" not in keys for keys in (lift["put"], quad1["put"]))
    observer = _rules_of(acl, "observer")
    assert set(observer) == {"declare_subscriber"}
    assert not any("clock" in key for key in observer["declare_subscriber"])


def _secure(name: str, certs, **options) -> ConnectionOptions:
    return ConnectionOptions(tls={"dir": str(certs), "name": name}, **options)


@pytest.mark.slow
def test_zenoh_drops_what_the_rules_do_not_allow(certs):
    endpoint = free_loopback_endpoint().replace("tcp/", "tls/")
    hub = _secure("coordinator", certs, mode="router", listen=(endpoint,),
                  access_control=access_control(DECLARED, "r1"))
    got: list[tuple[str, bytes]] = []
    with open_session(hub) as router:
        router.declare_subscriber("sg/r1/**", lambda s: got.append((str(s.key_expr), s.payload.to_bytes())))
        for name in ("lift", "quad1", "observer"):
            with open_session(_secure(name, certs, mode="client", connect=(endpoint,), listen=())) as client:
                time.sleep(0.3)
                for key in ("mav/1/in", "clock/done/lift", "clock/done/quad1", "clock/tick", "state/quad1"):
                    client.put(f"sg/r1/{key}", name.encode())
                time.sleep(0.5)
    assert sorted(got) == [("sg/r1/clock/done/lift", b"lift"), ("sg/r1/clock/done/quad1", b"quad1"),
                           ("sg/r1/mav/1/in", b"lift"), ("sg/r1/state/quad1", b"quad1")]


def test_a_client_without_a_certificate_cannot_open_a_session(certs):
    endpoint = free_loopback_endpoint().replace("tcp/", "tls/")
    hub = _secure("coordinator", certs, mode="router", listen=(endpoint,),
                  access_control=access_control(DECLARED, "r1"))
    with open_session(hub):
        config = zenoh.Config()
        config.insert_json5("mode", '"client"')
        config.insert_json5("connect/endpoints", json.dumps([endpoint]))
        config.insert_json5("transport/link/tls", json.dumps(
            {"root_ca_certificate": str(certs / "ca.crt"), "enable_mtls": True}))
        with pytest.raises(zenoh.ZError):
            zenoh.open(config)


def test_done_keys_refuse_a_message_on_an_undeclared_key():
    check = DoneKeys(DECLARED)
    block = encode_messages([(0, "state/quad1", b"x"), (1, "mav/1/in", b"y")])
    assert check.undeclared("quad1", 2, block) == "'mav/1/in'"
    assert check.undeclared("lift", 1, encode_messages([(0, "mav/1/in", b"y")])) is None
    assert check.undeclared("stranger", 1, encode_messages([(0, "mav/1/in", b"y")])) == "'mav/1/in'"
    assert check.undeclared("lift", 2, encode_done(0, 0, b"")[:3]).startswith("an unreadable")


REFUSAL_LOG_SCRIPT = """
import sys, time
from bridge.connection import ConnectionOptions, open_session
from bridge.security.acl import access_control
certs, endpoint = sys.argv[1], sys.argv[2]
declared = {"quad1": (("state/quad1",), ("mav/1/in",)), "lift": (("mav/1/in",), ("mav/1/out",))}
hub = ConnectionOptions(tls={"dir": certs, "name": "coordinator"}, mode="router", listen=(endpoint,),
                        access_control=access_control(declared, "r1"))
rogue = ConnectionOptions(tls={"dir": certs, "name": "quad1"}, mode="client", connect=(endpoint,), listen=())
with open_session(hub), open_session(rogue) as client:
    time.sleep(0.3)
    client.put("sg/r1/mav/1/in", b"arm")
    time.sleep(0.5)
"""


@pytest.mark.parametrize("rust_log", [None, "zenoh::net::routing::interceptor::access_control=trace"])
@pytest.mark.slow
def test_a_refused_put_is_named_in_the_routers_log_when_asked_for(certs, rust_log):
    """zenoh drops a refused put without telling the run; RUST_LOG makes the router name it."""
    import os
    import subprocess
    import sys

    from conftest import REPO

    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    if rust_log:
        env["RUST_LOG"] = rust_log
    endpoint = free_loopback_endpoint().replace("tcp/", "tls/")
    result = subprocess.run([sys.executable, "-c", REFUSAL_LOG_SCRIPT, str(certs), endpoint],
                            capture_output=True, text=True, timeout=60, cwd=REPO, env=env)
    assert result.returncode == 0, result.stderr
    named = [line for line in (result.stdout + result.stderr).splitlines()  # zenoh logs to stdout
             if "CertCommonName(quad1)" in line and "unauthorized to Put (ingress) on sg/r1/mav/1/in" in line]
    assert bool(named) == bool(rust_log), (result.stdout + result.stderr)[-2000:]
