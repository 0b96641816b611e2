"""A secure run across hosts: TLS with mutual authentication and access control.

The network-namespace LAN of tests/test_multihost_netns.py: the coordinator on host 1
(``--listen tls/10.99.0.1:7447 --tls certs``, quad1 started beside it), the lift mission
on host 2 as an external participant holding only its own certificate, and on host 3 an
observer and the rogues. The secure run's outputs must be byte for byte those of the plain
``skyground run lift`` on one machine, while every rogue attempt is refused:

* no certificate, a certificate of another CA, plain TCP: the TLS handshake fails, the
  rogue cannot open a session, so it can neither join nor read (zenoh);
* quad1's certificate in another process: its puts on ``mav/1/in``, ``clock/done/lift``
  and ``clock/tick`` are dropped by the coordinator's access control (zenoh); a done on
  its own ``clock/done/quad1`` carrying a message on ``mav/1/in`` is refused by the
  coordinator's check of the keys inside dones, with a line naming quad1 (skyground).
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import REPO, read_summary, run_cli
from test_multihost_netns import PORT, Lan, _lan, _wait_for_config

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("no_leftover_processes")]

RUN_WAIT_S = 90.0
OUTPUTS = ("quad1.csv", "quad1.tlog")  # written on host 1 (the coordinator's run folder)
LIFT_OUTPUTS = ("lift.csv", "lift_z.png", "lift_mass.png", "lift_errors.png")  # on host 2

# A process on host 3: argv = role, certificate folder (or ""), its certificate name (or
# ""), endpoint, run id. Prints one line per event; runs until its standard input closes.
ROGUE_SCRIPT = r"""
import json, sys, zenoh
from bridge.schemas.clock import encode_done, encode_messages, encode_tick, decode_tick, TickKind
role, folder, name, endpoint, run = sys.argv[1:6]
config = zenoh.Config()
config.insert_json5("mode", '"client"')
config.insert_json5("connect/endpoints", json.dumps([endpoint]))
config.insert_json5("scouting/multicast/enabled", "false")
tls = {"root_ca_certificate": f"{folder}/ca.crt", "enable_mtls": True, "verify_name_on_connect": True}
if name:
    tls.update(connect_private_key=f"{folder}/{name}.key", connect_certificate=f"{folder}/{name}.crt")
config.insert_json5("transport/link/tls", json.dumps(tls))
try:
    session = zenoh.open(config)
except zenoh.ZError as exc:
    print("refused:", str(exc).splitlines()[0], flush=True)
    sys.exit(3)
prefix = f"sg/{run}"
heard = []
if role == "observer":
    session.declare_subscriber(f"{prefix}/mav/1/in", lambda s: heard.append(s.payload.to_bytes()))
    print("ready", flush=True)
    sys.stdin.read()
    session.close()
    print(json.dumps({"frames": len(heard), "rogue": sum(b"ROGUE" in p for p in heard)}), flush=True)
    sys.exit(0)
# a participant's certificate in the wrong hands: read everything, forge whatever it can
everything = session.declare_subscriber(f"{prefix}/**", lambda s: heard.append(str(s.key_expr)))
ticks = session.declare_subscriber(f"{prefix}/clock/tick")
junk = encode_messages([(0, "mav/1/in", b"ROGUE")])
print("ready", flush=True)
attempts = 0
while True:
    sample = ticks.recv()
    raw = sample.payload.to_bytes()
    if not raw:
        continue
    step, _, kind, _ = decode_tick(raw)
    if kind == TickKind.STOP:
        break
    for key, payload in (("mav/1/in", b"ROGUE"), ("clock/done/lift", encode_done(step, 1, junk)),
                         ("clock/done/quad1", encode_done(step, 1, junk)),
                         ("clock/tick", encode_tick(step + 1, 0, TickKind.STOP, []))):
        session.put(f"{prefix}/{key}", payload, allowed_destination=zenoh.Locality.REMOTE)
    attempts += 1
print(json.dumps({"attempts": attempts, "heard": sorted(set(heard))}), flush=True)
session.close()
"""


@pytest.fixture
def lan3(tmp_path):
    yield from _lan(tmp_path, 3)


@pytest.fixture
def plain_lift(lift_bus_run) -> Path:
    """The bundled lift run, all on one machine over plain TCP (the session's shared run): the reference."""
    return lift_bus_run[0]


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _deterministic(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in summary["nondeterministic_keys"]}


def _split_lift(folder: Path) -> Path:
    """The bundled lift scenario with the mission started by hand on another host."""
    text = (REPO / "mission" / "scenarios" / "lift.toml").read_text()
    line = 'name = "lift"\n'
    assert text.count(line) == 1
    path = folder / "lift-split.toml"
    path.write_text('name = "lift"\n' + text.replace(line, line + "external = true\n"))
    return path


def _wait_line(proc: subprocess.Popen, text: str, timeout_s: float = 20.0) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        log = proc.log_path.read_text()
        if text in log or proc.poll() is not None:
            return log
        time.sleep(0.05)
    raise AssertionError(f"{proc.log_path.name}: no {text!r} within {timeout_s} s")


def _host_certs(certs: Path, dest: Path, name: str) -> Path:
    """What a host holds: the CA certificate and its own certificate and key, nothing else."""
    dest.mkdir(parents=True)
    for file in ("ca.crt", f"{name}.crt", f"{name}.key"):
        shutil.copy(certs / file, dest / file)
    return dest


def test_lift_over_tls_with_acl_matches_plain_run_and_refuses_rogues(lan3: Lan, tmp_path, plain_lift):
    address = lan3.address(0)
    endpoint = f"tls/{address}:{PORT}"
    certs = tmp_path / "certs"
    made = run_cli("certs", "init", str(certs), "--scenario", "lift", "--host", address)
    assert made.returncode == 0, made.stderr
    stranger = tmp_path / "stranger"  # a CA of its own, certificates for the same names
    assert run_cli("certs", "init", str(stranger), "--scenario", "lift").returncode == 0
    run_dir = tmp_path / "run"
    coordinator = lan3.start(0, [sys.executable, "-m", "skyground", "run", str(_split_lift(tmp_path)), "--out",
                                 str(run_dir), "--no-progress", "--listen", endpoint, "--tls", str(certs)],
                             "coordinator")
    config = _wait_for_config(run_dir, "lift", coordinator)
    run_id = json.loads(config.read_text())["run_id"]

    def on_host3(role: str, folder: Path | str, name: str, where: str = endpoint) -> subprocess.Popen:
        return lan3.start(2, [sys.executable, "-c", ROGUE_SCRIPT, role, str(folder), name, where, run_id],
                          role, stdin=subprocess.PIPE)

    observer = on_host3("observer", _host_certs(certs, tmp_path / "observer-certs", "observer"), "observer")
    rogue = on_host3("rogue", _host_certs(certs, tmp_path / "rogue-certs", "quad1"), "quad1")
    for proc in (observer, rogue):
        assert "ready" in _wait_line(proc, "ready"), proc.log_path.read_text()
    outsiders = {
        "no-cert": on_host3("no-cert", certs, ""),
        "other-ca": on_host3("other-ca", stranger, "lift"),
        "plain-tcp": on_host3("plain-tcp", certs, "lift", f"tcp/{address}:{PORT}"),
    }
    lift_host = tmp_path / "host-lift"
    lift = lan3.start(1, [sys.executable, "-m", "bridge.runner", "--config", str(config), "--connect", endpoint,
                          "--tls", str(_host_certs(certs, lift_host / "certs", "lift")),
                          "--out-dir", str(lift_host / "out")],
                      "lift", env={"SKYGROUND_RUN_ID": run_id, "SKYGROUND_PARTICIPANT": "lift"})
    for name, proc in outsiders.items():
        assert proc.wait(30) == 3, f"{name}: {proc.log_path.read_text()}"
        assert proc.log_path.read_text().startswith("refused:"), proc.log_path.read_text()
    assert coordinator.wait(RUN_WAIT_S) == 0, coordinator.log_path.read_text()
    assert lift.wait(15) == 0, lift.log_path.read_text()
    assert rogue.wait(15) == 0, rogue.log_path.read_text()
    observer.stdin.close()
    assert observer.wait(15) == 0, observer.log_path.read_text()

    # the same bytes as the plain run on one machine
    assert _deterministic(read_summary(run_dir)) == _deterministic(read_summary(plain_lift))
    for name in OUTPUTS:
        assert _digest(run_dir / name) == _digest(plain_lift / name), name
    for name in LIFT_OUTPUTS:
        assert _digest(lift_host / "out" / name) == _digest(plain_lift / name), name

    # the rogue was connected all along and tried every step, and got nowhere
    forged = json.loads(rogue.log_path.read_text().splitlines()[-1])
    assert forged["attempts"] > 1000
    assert forged["heard"] == [f"sg/{run_id}/clock/tick"], "the rogue read more than its certificate allows"
    seen = json.loads(observer.log_path.read_text().splitlines()[-1])
    assert seen["frames"] > 100 and seen["rogue"] == 0, seen
    refusals = [line for line in coordinator.log_path.read_text().splitlines() if "refused" in line]
    assert any("claiming to be from participant 'quad1': it carries 'mav/1/in', a key 'quad1' did not declare"
               in line for line in refusals), refusals
    assert all("'quad1'" in line for line in refusals), refusals  # only the done zenoh let through
    refused = read_summary(run_dir)["barrier"]["dones_refused"]
    assert list(refused) == ["quad1"] and refused["quad1"] > 1000, refused  # counted in the summary too
