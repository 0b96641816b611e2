"""The secure compose file's topology on loopback: a zenoh router opened from the
``zenohd.json5`` that ``skyground certs init`` writes (TLS, mutual authentication, the
scenario's access control for any run id), the coordinator and its participants its
clients, with the plain run's bytes."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import read_summary, run_cli
from bridge.connection import free_loopback_endpoint

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

ROUTER_SCRIPT = """
import json, sys, zenoh
config = zenoh.Config.from_file(sys.argv[1])
config.insert_json5("listen/endpoints", json.dumps([sys.argv[2]]))
with zenoh.open(config):
    print("router up", flush=True)
    sys.stdin.read()
"""


def _deterministic(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in summary["nondeterministic_keys"]}


def test_run_through_the_generated_router_config(tmp_path):
    certs = tmp_path / "certs"
    made = run_cli("certs", "init", str(certs), "--scenario", "pingpong", "--router-dir", str(certs))
    assert made.returncode == 0, made.stderr
    endpoint = free_loopback_endpoint().replace("tcp/", "tls/")
    router = subprocess.Popen([sys.executable, "-c", ROUTER_SCRIPT, str(certs / "zenohd.json5"), endpoint],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert router.stdout.readline().strip() == "router up"
        secure, plain = tmp_path / "secure", tmp_path / "plain"
        done = run_cli("run", "pingpong", "--duration", "3", "--no-progress", "--out", str(secure),
                       "--connect", endpoint, "--tls", str(certs))
        assert done.returncode == 0, done.stderr
        # plain TCP to the router is refused: nothing but TLS listens there
        refused = run_cli("run", "pingpong", "--duration", "3", "--no-progress", "--out", str(tmp_path / "x"),
                          "--connect", endpoint.replace("tls/", "tcp/"))
        assert refused.returncode == 1 and "cannot open the zenoh session" in refused.stderr
        assert not (tmp_path / "x").exists()
    finally:
        router.stdin.close()
        router.wait(10)
    assert run_cli("run", "pingpong", "--duration", "3", "--no-progress", "--out", str(plain)).returncode == 0
    assert _deterministic(read_summary(secure)) == _deterministic(read_summary(plain))
