"""docs/multihost.md's audit of the access control: report what zenoh refused, nothing else.

A router session with the generated access control (TLS, mutual authentication) stands for
the coordinator, in a subprocess started with zenoh's access-control trace log. Clients
with the run's certificates put where they may (some through declared publishers, whose
checks zenoh caches, some without) and where they may not; an observer counts what was
delivered. zenoh's log holds "is unauthorized" lines for delivered messages and for
messages nobody sent; ``python -m bridge.security.refusals`` must list exactly the refused
messages, with their number.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from bridge.connection import free_loopback_endpoint
from bridge.security.certs import init_certs
from bridge.security.refusals import Refusal, main, refusals

from conftest import REPO

pytestmark = pytest.mark.slow

TRACE = "zenoh::net::routing::interceptor::access_control=trace"

SCRIPT = """
import sys, time
from bridge.connection import ConnectionOptions, open_session
from bridge.security.acl import access_control
certs, endpoint = sys.argv[1], sys.argv[2]
declared = {"quad1": (("state/quad1",), ("mav/1/in",)), "lift": (("mav/1/in",), ("state/quad1",))}
hub = ConnectionOptions(tls={"dir": certs, "name": "coordinator"}, mode="router", listen=(endpoint,),
                        access_control=access_control(declared, "r1"))
def client(name):
    return ConnectionOptions(tls={"dir": certs, "name": name}, mode="client", connect=(endpoint,), listen=())
got = []
with open_session(hub), open_session(client("observer")) as observer, \\
        open_session(client("lift")) as lift, open_session(client("quad1")) as quad1:
    observer.declare_subscriber("sg/r1/mav/**", lambda s: got.append(str(s.key_expr)))
    observer.declare_subscriber("sg/r1/state/**", lambda s: got.append(str(s.key_expr)))
    time.sleep(0.5)
    for i in range(3):
        lift.put("sg/r1/mav/1/in", b"ok")           # allowed, checked afresh each time
    for i in range(2):
        lift.put("sg/r1/state/quad1", b"forged")     # refused, checked afresh each time
    quad1.declare_subscriber("sg/r1/**", lambda s: None)  # refused: it would read the clock
    rogue = quad1.declare_publisher("sg/r1/mav/1/in")
    own = quad1.declare_publisher("sg/r1/state/quad1")
    time.sleep(0.3)
    for i in range(3):
        rogue.put(b"arm")                            # refused, from zenoh's cache
    for i in range(4):
        own.put(b"state")                            # allowed, from zenoh's cache
    time.sleep(0.5)
print("DELIVERED", sorted(got), flush=True)
"""


@pytest.fixture(scope="module")
def trace_log(tmp_path_factory):
    certs = tmp_path_factory.mktemp("certs") / "certs"
    init_certs(certs, ["quad1", "lift"])
    endpoint = free_loopback_endpoint().replace("tcp/", "tls/")
    env = {**os.environ, "RUST_LOG": TRACE}
    result = subprocess.run([sys.executable, "-c", SCRIPT, str(certs), endpoint], capture_output=True,
                            text=True, timeout=60, cwd=REPO, env=env)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout + result.stderr  # zenoh logs to stdout


def test_only_the_refused_messages_are_reported(trace_log):
    delivered = next(line for line in trace_log.splitlines() if line.startswith("DELIVERED"))
    assert delivered == "DELIVERED " + str(sorted(["sg/r1/mav/1/in"] * 3 + ["sg/r1/state/quad1"] * 4))
    assert refusals(trace_log.splitlines()) == {
        Refusal("lift", "Put", "ingress", "sg/r1/state/quad1"): 2,
        Refusal("quad1", "Declare Subscriber", "ingress", "sg/r1/**"): 1,
        Refusal("quad1", "Put", "ingress", "sg/r1/mav/1/in"): 3,
    }
    # what the former recipe counted: far more "unauthorized" lines than refusals
    assert sum("is unauthorized" in line for line in trace_log.splitlines()) > 20


def test_the_command_prints_one_line_per_kind(trace_log, tmp_path, capsys):
    log = tmp_path / "coordinator.log"
    log.write_text(trace_log)
    assert main([str(log)]) == 0
    assert sorted(capsys.readouterr().out.splitlines()) == [  # in log order: clients race
        "lift: 2 x Put (ingress) on sg/r1/state/quad1",
        "quad1: 1 x Declare Subscriber (ingress) on sg/r1/**",
        "quad1: 3 x Put (ingress) on sg/r1/mav/1/in",
    ]
    assert main([str(tmp_path / "missing.log")]) == 2
    assert "missing.log" in capsys.readouterr().err
