"""The lockstep bus across hosts, with Linux network namespaces standing in for machines.

Each test builds its own little LAN: a "switch" namespace holding a bridge, and two or
three "host" namespaces each plugged into it by a veth pair, addressed 10.99.0.<i>/24.
Every interface and address lives inside namespaces this test creates (the veth ends
are created directly inside them, never in the host's namespace); nothing routes out of
them, and everything is deleted in the fixture's teardown, also when a test fails.

Processes run in those namespaces through ``ip netns exec``: the coordinator
(``python -m skyground run ... --listen tcp/10.99.0.1:7447``) on one host, external
pingpong participants (``python -m bridge.runner --config ... --connect ...``) on the
others, exactly as a user would start them on separate machines. A zenoh router, when a
test needs one, is a zenoh session in router mode opened from docker/zenohd.json5, the
file the compose deployment gives zenohd.

Needs root (``ip netns add``); skipped with the reason when that is not permitted.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from itertools import count
from pathlib import Path

import pytest

from conftest import REPO, read_summary, run_cli

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

PORT = 7447  # free in every namespace: each has its own port space
DURATION_S = 10.0  # 1000 bus steps
STEPS = 1000
JOIN_WAIT_S = 30.0
RUN_WAIT_S = 120.0
_serial = count()

ROUTER_SCRIPT = """
import json, sys, zenoh
config = zenoh.Config.from_file(sys.argv[1])
config.insert_json5("listen/endpoints", json.dumps([sys.argv[2]]))
with zenoh.open(config):
    print("router up", flush=True)
    sys.stdin.read()  # until the test closes our standard input
"""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10, check=check)


class Lan:
    """Host namespaces on one bridged LAN, and the processes started in them."""

    def __init__(self, hosts: int, workdir: Path) -> None:
        tag = f"sg{os.getpid()}x{next(_serial)}"
        self.switch = f"{tag}sw"
        self.hosts = [f"{tag}h{i}" for i in range(1, hosts + 1)]
        self.workdir = workdir
        self.procs: list[subprocess.Popen] = []
        self._created: list[str] = []
        self._logs = []

    def address(self, index: int) -> str:
        """IPv4 address of host ``index`` (0-based)."""
        return f"10.99.0.{index + 1}"

    def build(self) -> None:
        for ns in [self.switch, *self.hosts]:
            _ip("netns", "add", ns)
            self._created.append(ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        _ip("-n", self.switch, "link", "add", "br0", "type", "bridge")
        _ip("-n", self.switch, "link", "set", "br0", "up")
        for index, ns in enumerate(self.hosts):
            port = f"p{index}"
            # Both ends are born inside our namespaces: the host's interfaces are untouched.
            _ip("-n", self.switch, "link", "add", port, "type", "veth", "peer", "name", "eth0", "netns", ns)
            _ip("-n", self.switch, "link", "set", port, "master", "br0")
            _ip("-n", self.switch, "link", "set", port, "up")
            _ip("-n", ns, "addr", "add", f"{self.address(index)}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")

    def start(self, host: int, argv: list[str], name: str, env: dict | None = None,
              stdin=subprocess.DEVNULL) -> subprocess.Popen:
        """Start ``argv`` inside host namespace ``host``; output goes to ``<name>.log``."""
        log = open(self.workdir / f"{name}.log", "wb")  # noqa: SIM115 - closed in teardown
        self._logs.append(log)
        proc = subprocess.Popen(
            ["ip", "netns", "exec", self.hosts[host], *argv],
            cwd=REPO, stdin=stdin, stdout=log, stderr=log,
            env=dict(os.environ, **(env or {})), start_new_session=True,
        )
        proc.log_path = self.workdir / f"{name}.log"
        self.procs.append(proc)
        return proc

    def link_bytes(self, host: int) -> tuple[int, int]:
        """(received, sent) bytes on host ``host``'s LAN interface."""
        info = json.loads(_ip("-n", self.hosts[host], "-j", "-s", "link", "show", "eth0").stdout)
        stats = info[0]["stats64"]
        return stats["rx"]["bytes"], stats["tx"]["bytes"]

    def cut(self, host: int) -> None:
        """Pull host ``host``'s cable: its interface goes down, no FIN or RST is sent."""
        _ip("-n", self.hosts[host], "link", "set", "eth0", "down")

    def teardown(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                pass
        for ns in self._created:
            # Anything still inside our namespaces was started by this test (the launcher's
            # children, say): end it by pid before the namespace goes.
            pids = _ip("netns", "pids", ns, check=False).stdout.split()
            for pid in pids:
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except ProcessLookupError:
                    pass
        for ns in reversed(self._created):
            _ip("netns", "del", ns, check=False)
        for log in self._logs:
            log.close()


def _lan(tmp_path: Path, hosts: int):
    if shutil.which("ip") is None:
        pytest.skip("iproute2 `ip` is not installed")
    probe = f"sg{os.getpid()}probe{next(_serial)}"
    added = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if added.returncode != 0:
        pytest.skip(f"`ip netns add` is not permitted here: {added.stderr.strip()}")
    _ip("netns", "del", probe, check=False)
    lan = Lan(hosts, tmp_path)
    try:
        lan.build()
        yield lan
    finally:
        lan.teardown()
    leftover = set(_ip("netns", "list").stdout.split()) & set(lan._created)
    assert not leftover, f"namespaces left behind: {leftover}"


@pytest.fixture
def lan3(tmp_path):
    yield from _lan(tmp_path, 3)


@pytest.fixture(scope="module")
def loopback_summary(tmp_path_factory) -> dict:
    """The bundled pingpong run all-local on loopback: the reference for determinism."""
    out = tmp_path_factory.mktemp("loopback") / "run"
    result = run_cli("run", "pingpong", "--out", str(out), "--duration", str(DURATION_S), "--no-progress")
    assert result.returncode == 0, result.stderr
    return read_summary(out)


def _split_scenario(folder: Path, external: tuple[str, ...], **bus: float) -> Path:
    """The bundled pingpong scenario with ``external`` participants started by hand."""
    text = (REPO / "mission" / "scenarios" / "pingpong.toml").read_text()
    for name in external:
        line = f'name = "{name}"\n'
        assert text.count(line) == 1, f"bundled pingpong has no participant {name}"
        text = text.replace(line, line + "external = true\n")
    for key, value in bus.items():
        text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, flags=re.M)
        assert n == 1, key
    path = folder / "split.toml"
    path.write_text('name = "pingpong"\n' + text)
    parsed = tomllib.loads(path.read_text())
    assert {p["name"] for p in parsed["participants"] if p.get("external")} == set(external)
    return path


def _wait_for_config(run_dir: Path, name: str, coordinator: subprocess.Popen) -> Path:
    """The config the launcher writes for an external participant, once it is complete."""
    path = run_dir / "logs" / f"{name}.config.json"
    deadline = time.monotonic() + JOIN_WAIT_S
    while time.monotonic() < deadline:
        assert coordinator.poll() is None, coordinator.log_path.read_text()
        try:
            json.loads(path.read_text())
            return path
        except (OSError, ValueError):
            time.sleep(0.1)
    raise AssertionError(f"the launcher never wrote {path}")


def _start_external(lan: Lan, host: int, run_dir: Path, name: str, coordinator, endpoint: str):
    """Copy the participant's config to its "host" and start it there, as a user would."""
    host_dir = lan.workdir / f"host-{name}"
    host_dir.mkdir()
    config = host_dir / "config.json"
    shutil.copy(_wait_for_config(run_dir, name, coordinator), config)
    run_id = json.loads(config.read_text())["run_id"]
    return lan.start(
        host,
        [sys.executable, "-m", "bridge.runner", "--config", str(config), "--connect", endpoint,
         "--out-dir", str(host_dir / "out")],
        name,
        # marks the process as part of the run for the no_leftover_processes fixture
        env={"SKYGROUND_RUN_ID": run_id, "SKYGROUND_PARTICIPANT": name},
    )


def _start_coordinator(lan: Lan, host: int, scenario: Path, run_dir: Path, *options: str, duration=DURATION_S):
    return lan.start(
        host,
        [sys.executable, "-m", "skyground", "run", str(scenario), "--out", str(run_dir),
         "--duration", str(duration), "--no-progress", *options],
        "coordinator",
    )


def _assert_lockstep(summary: dict) -> None:
    """The checks of test_every_message_arrives_once_in_order_next_step."""
    assert summary["completed"] is True and summary["error"] is None
    assert summary["steps"] == STEPS
    participants = summary["participants"]
    sent = {name: p["sent"] for name, p in participants.items()}
    assert len(sent) == 4 and all(n >= STEPS for n in sent.values())
    for name, p in participants.items():
        assert p["received"] == sent, f"{name} lost or duplicated messages"
        assert p["late"] == 0 and p["out_of_order"] == 0
    assert len({p["digest"] for p in participants.values()}) == 1


def _deterministic(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in summary["nondeterministic_keys"]}


def test_remote_coordinator_every_message_arrives_and_matches_loopback(lan3, tmp_path, loopback_summary):
    """Coordinator on host 1 (``--listen``), bravo on host 2, charlie on host 3."""
    scenario = _split_scenario(tmp_path, ("bravo", "charlie"))
    endpoint = f"tcp/{lan3.address(0)}:{PORT}"
    run_dir = tmp_path / "run"
    coordinator = _start_coordinator(lan3, 0, scenario, run_dir, "--listen", endpoint)
    remotes = {
        name: _start_external(lan3, host, run_dir, name, coordinator, endpoint)
        for host, name in ((1, "bravo"), (2, "charlie"))
    }
    assert coordinator.wait(RUN_WAIT_S) == 0, coordinator.log_path.read_text()
    for name, proc in remotes.items():
        assert proc.wait(15) == 0, proc.log_path.read_text()
    summary = read_summary(run_dir)
    _assert_lockstep(summary)
    # the remote participants' traffic really crossed the LAN, a few bytes per step at least
    for host in (1, 2):
        received, sent = lan3.link_bytes(host)
        assert received > 50 * STEPS and sent > 50 * STEPS
    # determinism across hosts: the same bytes as the same scenario on one machine
    assert _deterministic(summary) == _deterministic(loopback_summary)


def test_router_topology_of_the_compose_file(lan3, tmp_path, loopback_summary):
    """docker-compose.yml's shape: router (docker/zenohd.json5) on host 1, coordinator
    ``--connect`` to it on host 2, external charlie and delta on host 3."""
    router_endpoint = f"tcp/{lan3.address(0)}:{PORT}"
    router = lan3.start(
        0, [sys.executable, "-c", ROUTER_SCRIPT, str(REPO / "docker" / "zenohd.json5"), router_endpoint],
        "router", stdin=subprocess.PIPE,
    )
    deadline = time.monotonic() + 15
    while "router up" not in router.log_path.read_text():
        assert router.poll() is None and time.monotonic() < deadline, router.log_path.read_text()
        time.sleep(0.1)
    scenario = _split_scenario(tmp_path, ("charlie", "delta"), join_timeout_s=6.0)
    run_dir = tmp_path / "run"
    coordinator = _start_coordinator(lan3, 1, scenario, run_dir, "--connect", router_endpoint)
    remotes = [
        _start_external(lan3, 2, run_dir, name, coordinator, router_endpoint)
        for name in ("charlie", "delta")
    ]
    assert coordinator.wait(RUN_WAIT_S) == 0, coordinator.log_path.read_text()
    for proc in remotes:
        assert proc.wait(15) == 0, proc.log_path.read_text()
    router.stdin.close()
    assert router.wait(10) == 0
    summary = read_summary(run_dir)
    _assert_lockstep(summary)
    # hosts 2 and 3 share no direct session: all their traffic went through the router
    received, sent = lan3.link_bytes(0)
    assert received > 100 * STEPS and sent > 100 * STEPS
    assert _deterministic(summary) == _deterministic(loopback_summary)


def _start_long_run(lan: Lan, tmp_path: Path, timeout_s: float):
    """A 60 s pingpong run with bravo on host 2 and charlie on host 3, once it is stepping."""
    scenario = _split_scenario(tmp_path, ("bravo", "charlie"), timeout_s=timeout_s)
    endpoint = f"tcp/{lan.address(0)}:{PORT}"
    run_dir = tmp_path / "run"
    coordinator = _start_coordinator(lan, 0, scenario, run_dir, "--listen", endpoint, duration=60.0)
    bravo = _start_external(lan, 1, run_dir, "bravo", coordinator, endpoint)
    charlie = _start_external(lan, 2, run_dir, "charlie", coordinator, endpoint)
    # stepping: bytes keep flowing over bravo's link
    deadline = time.monotonic() + JOIN_WAIT_S
    while lan.link_bytes(1)[0] < 200 * 50:
        assert coordinator.poll() is None, coordinator.log_path.read_text()
        assert time.monotonic() < deadline, "the run never started stepping"
        time.sleep(0.1)
    time.sleep(0.5)
    assert coordinator.poll() is None, "the run ended before the failure was injected"
    return run_dir, coordinator, bravo, charlie


@pytest.mark.alone
def test_sigkilled_remote_participant_ends_run_with_named_error(lan3, tmp_path):
    timeout_s = 5.0
    run_dir, coordinator, bravo, charlie = _start_long_run(lan3, tmp_path, timeout_s)
    os.kill(bravo.pid, signal.SIGKILL)
    killed = time.monotonic()
    assert coordinator.wait(timeout_s + 10) == 1
    ended = time.monotonic() - killed
    log = coordinator.log_path.read_text()
    match = re.search(r"participant '?bravo'? [^\n]*at step (\d+)|participant\(s\) bravo did not finish step (\d+)", log)
    assert match, log
    step = int(match.group(1) or match.group(2))
    # detected within the bus timeout; 2 s more for the launcher to stop its own children
    assert ended < timeout_s + 2.0, f"run ended {ended:.1f} s after the kill"
    summary = read_summary(run_dir)
    assert summary["completed"] is False and "bravo" in summary["error"]
    assert 0 < summary["steps"] == step < 6000
    # the surviving remote participant notices the coordinator is gone and exits on its own
    assert charlie.wait(timeout_s + 10) == 1
    assert "coordinator gone" in charlie.log_path.read_text()


@pytest.mark.alone
def test_cut_link_to_remote_participant_ends_run_within_timeout(lan3, tmp_path):
    """A pulled cable sends no FIN: only the bus timeout can notice it."""
    timeout_s = 3.0
    run_dir, coordinator, bravo, charlie = _start_long_run(lan3, tmp_path, timeout_s)
    lan3.cut(1)
    cut = time.monotonic()
    try:
        code = coordinator.wait(timeout_s + 3.0)  # the timeout, one poll, stopping children
    except subprocess.TimeoutExpired:
        code = coordinator.wait(30)
    ended = time.monotonic() - cut
    log = coordinator.log_path.read_text()
    assert code == 1
    match = re.search(r"participant\(s\) bravo did not finish step (\d+) within 3 s", log)
    assert match, log
    summary = read_summary(run_dir)
    assert summary["completed"] is False and summary["steps"] == int(match.group(1))
    assert timeout_s <= ended < timeout_s + 3.0, f"run ended {ended:.1f} s after the cut"
    # the cut-off participant gives up within its own timeout, with a one-line reason
    assert bravo.wait(timeout_s + 10) == 1
    bravo_log = bravo.log_path.read_text()
    assert "coordinator gone" in bravo_log and "Traceback" not in bravo_log, bravo_log
    assert charlie.wait(timeout_s + 10) == 1
