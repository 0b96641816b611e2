"""``skyground router``: a run through it on loopback, plain and secure, and its probe.

Real processes: the router command, ``skyground run --connect`` to it (the launcher's
participants are then zenoh clients of the router, so every message of the run crosses
it), and ``skyground router --probe`` against it. Ports are free loopback ports.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bridge.connection import free_loopback_endpoint
from bus_helpers import assert_lockstep, deterministic
from conftest import REPO, read_summary, run_cli

pytestmark = pytest.mark.usefixtures("no_leftover_processes")

SCENARIO = """\
name = "pingpong-pair"
description = "two pingpong participants through a router"
seed = 1
step_s = 0.01
duration_s = 1.0

[bus]
timeout_s = 10.0
join_timeout_s = 30.0

[[participants]]
name = "alpha"
module = "mission.pingpong"
params = { burst = 3 }

[[participants]]
name = "bravo"
module = "mission.pingpong"
params = { burst = 1 }
"""
STEPS = 100
UP_WAIT_S = 20.0
STOP_WAIT_S = 10.0


class Router:
    """A ``skyground router`` process; stopped with SIGTERM (or killed) when the test ends."""

    def __init__(self, log: Path, *args: str) -> None:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, (str(REPO), os.environ.get("PYTHONPATH")))))
        self.log = log
        self._log_file = open(log, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen([sys.executable, "-m", "skyground", "router", *args], cwd=REPO, env=env,
                                     stdout=self._log_file, stderr=subprocess.STDOUT, start_new_session=True)

    def wait_up(self) -> None:
        deadline = time.monotonic() + UP_WAIT_S
        while "listening on" not in self.log.read_text():
            assert self.proc.poll() is None, f"router exited {self.proc.returncode}: {self.log.read_text()}"
            assert time.monotonic() < deadline, f"router not up after {UP_WAIT_S} s: {self.log.read_text()}"
            time.sleep(0.1)

    def stop(self) -> int:
        """SIGTERM; the exit code (the router is killed if it ignores it)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(STOP_WAIT_S)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(5)
            raise
        finally:
            self._log_file.close()


@pytest.fixture
def scenario(tmp_path) -> Path:
    path = tmp_path / "pingpong-pair.toml"
    path.write_text(SCENARIO)
    return path


@pytest.fixture
def start_router(tmp_path):
    routers: list[Router] = []

    def start(*args: str) -> Router:
        router = Router(tmp_path / f"router{len(routers)}.log", *args)
        routers.append(router)
        router.wait_up()
        return router

    yield start
    for router in routers:
        router.stop()


def _run_through(scenario: Path, out: Path, endpoint: str, *options: str) -> dict:
    done = run_cli("run", str(scenario), "--connect", endpoint, "--out", str(out), "--no-progress", *options,
                   timeout=120)
    assert done.returncode == 0, done.stderr
    summary = read_summary(out)
    assert summary["completed"] and summary["steps"] == STEPS
    assert_lockstep(summary)
    return summary


@pytest.fixture
def loopback_summary(scenario, tmp_path) -> dict:
    """The same scenario on the default private loopback bus (no router)."""
    out = tmp_path / "loopback"
    done = run_cli("run", str(scenario), "--out", str(out), "--no-progress", timeout=120)
    assert done.returncode == 0, done.stderr
    return read_summary(out)


@pytest.mark.slow
def test_a_plain_run_through_the_router_equals_the_loopback_run(scenario, start_router, loopback_summary, tmp_path):
    endpoint = free_loopback_endpoint()
    router = start_router("--config", str(REPO / "docker" / "zenohd.json5"), "--listen", endpoint)
    assert run_cli("router", "--probe", endpoint, timeout=30).returncode == 0

    summary = _run_through(scenario, tmp_path / "routed", endpoint)

    assert deterministic(summary) == deterministic(loopback_summary)
    assert router.stop() == 0
    assert f"listening on {endpoint}" in router.log.read_text()


@pytest.mark.slow
def test_a_secure_run_through_the_router_with_the_certs_init_config(scenario, start_router, loopback_summary,
                                                                    tmp_path):
    certs = tmp_path / "certs"
    made = run_cli("certs", "init", str(certs), "--scenario", str(scenario), "--router-dir", str(certs))
    assert made.returncode == 0, made.stderr
    config = certs / "zenohd.json5"
    endpoint = free_loopback_endpoint().replace("tcp/", "tls/")

    # the generated config enforces access control: plain TCP is refused before listening
    refused = run_cli("router", "--config", str(config), "--listen", free_loopback_endpoint(), timeout=30)
    assert refused.returncode == 2 and "tls/" in refused.stderr

    router = start_router("--config", str(config), "--listen", endpoint)
    assert run_cli("router", "--probe", endpoint, "--tls", str(certs), timeout=30).returncode == 0
    # without a certificate the TLS port answers nobody
    assert run_cli("router", "--probe", endpoint, timeout=30).returncode == 1

    summary = _run_through(scenario, tmp_path / "secure", endpoint, "--tls", str(certs))

    assert summary["barrier"]["mode"] == "tick"
    assert summary["participants"]["alpha"]["digest"] == loopback_summary["participants"]["alpha"]["digest"]
    assert router.stop() == 0


def test_the_probe_fails_where_no_router_listens():
    done = run_cli("router", "--probe", free_loopback_endpoint(), timeout=30)
    assert done.returncode == 1 and "no router at tcp/127.0.0.1:" in done.stderr


def test_the_router_stops_on_sigint_with_exit_0(start_router):
    router = start_router("--listen", free_loopback_endpoint())
    router.proc.send_signal(signal.SIGINT)
    assert router.proc.wait(STOP_WAIT_S) == 0
