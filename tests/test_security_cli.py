"""`skyground certs init`, `run --tls` and `[bus.security]` as a user meets them: secure runs
give the plain run's bytes, bad certificate folders are one line, exit 2, no run folder."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time

import pytest

from conftest import REPO, read_summary, run_cli
from bridge.scenario import ScenarioError, load

pytestmark = pytest.mark.usefixtures("no_leftover_processes")

DURATION = "2"


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("certs") / "certs"
    made = run_cli("certs", "init", str(folder), "--scenario", "pingpong")
    assert made.returncode == 0, made.stderr
    return folder


def _deterministic(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in summary["nondeterministic_keys"]}


def test_certs_init_writes_a_ca_a_certificate_per_process_and_a_router_config(certs):
    names = ["alpha", "bravo", "charlie", "delta", "coordinator", "router", "observer"]
    for name in ["ca", *names]:
        assert (certs / f"{name}.crt").is_file() and (certs / f"{name}.key").is_file(), name
    assert oct((certs / "alpha.key").stat().st_mode & 0o777) == "0o600"
    subject = subprocess.run(["openssl", "x509", "-in", str(certs / "bravo.crt"), "-noout", "-subject"],
                             capture_output=True, text=True, check=True).stdout
    assert "CN = bravo" in subject
    import zenoh

    config = zenoh.Config.from_file(str(certs / "zenohd.json5"))  # zenoh itself accepts it
    assert json.loads(config.get_json("access_control/enabled")) is True
    assert json.loads(config.get_json("listen/endpoints")) == ["tls/0.0.0.0:7447"]


@pytest.mark.slow
def test_secure_run_has_the_plain_runs_bytes(certs, tmp_path):
    plain, secure = tmp_path / "plain", tmp_path / "secure"
    for out, extra in ((plain, ()), (secure, ("--tls", str(certs)))):
        done = run_cli("run", "pingpong", "--duration", DURATION, "--no-progress", "--out", str(out), *extra)
        assert done.returncode == 0, done.stderr
    assert _deterministic(read_summary(secure)) == _deterministic(read_summary(plain))
    assert read_summary(secure)["barrier"]["mode"] == "tick"  # every message passes the coordinator


@pytest.mark.slow
def test_scenario_security_table_switches_the_run_to_tls(certs, tmp_path):
    shutil.copytree(certs, tmp_path / "certs")
    text = (REPO / "mission" / "scenarios" / "pingpong.toml").read_text()
    scenario = tmp_path / "secure.toml"
    scenario.write_text(text + '\n[bus.security]\ntls = "certs"  # beside this file\n')
    assert load(str(scenario)).tls_dir == str(tmp_path / "certs")
    out = tmp_path / "run"
    done = run_cli("run", str(scenario), "--duration", DURATION, "--no-progress", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert read_summary(out)["barrier"]["mode"] == "tick"
    assert load(str(out / "scenario.toml")).tls_dir == str(tmp_path / "certs")  # its rerun is secure too
    scenario.write_text(text + '\n[bus.security]\ntsl = "certs"\n')
    with pytest.raises(ScenarioError, match=r"bus\.security\.tsl: unknown key"):
        load(str(scenario))


def _broken(certs, tmp_path, name: str):
    folder = tmp_path / name
    shutil.copytree(certs, folder)
    return folder


@pytest.mark.parametrize("case", ["no-folder", "no-cert", pytest.param("other-ca", marks=pytest.mark.slow),
                                  "tcp-listen", "in-process", "certs-exist"])
def test_bad_certificates_are_one_line_exit_2_and_no_run_folder(certs, tmp_path, case):
    out = tmp_path / "run"
    args = ["run", "pingpong", "--no-progress", "--out", str(out), "--tls"]
    if case == "no-folder":
        args += [str(tmp_path / "nowhere")]
        expected = "no such certificate folder"
    elif case == "no-cert":
        folder = _broken(certs, tmp_path, "certs")
        (folder / "charlie.crt").unlink()
        args += [str(folder)]
        expected = "no certificate for 'charlie' (charlie.crt missing)"
    elif case == "other-ca":
        folder = _broken(certs, tmp_path, "certs")
        assert run_cli("certs", "init", str(tmp_path / "other"), "--scenario", "pingpong").returncode == 0
        shutil.copy(tmp_path / "other" / "bravo.crt", folder / "bravo.crt")
        args += [str(folder)]
        expected = "bravo.crt is not valid for this CA"
    elif case == "in-process":
        args += [str(certs), "--in-process"]
        expected = "an in-process run has no bus to secure"
    elif case == "tcp-listen":
        args += [str(certs), "--listen", "tcp/127.0.0.1:7447"]
        expected = "a secure run accepts only tls/<host>:<port> endpoints"
    else:
        args = ["certs", "init", str(certs), "--scenario", "pingpong"]
        expected = "already holds a CA"
    done = run_cli(*args)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and expected in done.stderr and "Traceback" not in done.stderr
    assert not out.exists()


def test_runner_without_its_certificate_is_one_line_exit_2(certs, tmp_path):
    config = {"run_id": "r1", "name": "delta", "module": "mission.pingpong", "params": {}, "seed": 1,
              "step_us": 10000, "out_dir": str(tmp_path), "scenario": "pingpong", "participants": ["delta"],
              "connection": {"mode": "client", "connect": ["tls/127.0.0.1:9"], "listen": [],
                             "tls": {"dir": str(certs), "name": "delta"}}}
    path = tmp_path / "delta.config.json"
    path.write_text(json.dumps(config))
    host = tmp_path / "host-certs"
    host.mkdir()
    shutil.copy(certs / "ca.crt", host)
    done = subprocess.run([sys.executable, "-m", "bridge.runner", "--config", str(path), "--tls", str(host)],
                          capture_output=True, text=True, timeout=60, cwd=REPO)
    assert done.returncode == 2
    assert done.stderr.strip() == f"skyground participant delta: {host}: no certificate for 'delta' (delta.crt missing)"


@pytest.mark.slow
def test_participant_declaring_other_keys_than_the_scenario_gives_it_is_refused_at_join(tmp_path):
    """lift started by hand with another system id would put on mav/2/in: refused when it
    joins, with the key named, rather than every done of it refused later."""
    certs = tmp_path / "certs"
    assert run_cli("certs", "init", str(certs), "--scenario", "lift").returncode == 0
    out = tmp_path / "run"
    coordinator = subprocess.Popen(
        [sys.executable, "-m", "skyground", "run", "lift", "--external", "lift", "--tls", str(certs), "--out", str(out),
         "--no-progress", "--set", "bus.join_timeout_s=6"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        path = out / "logs" / "lift.config.json"
        deadline = time.monotonic() + 30
        while not path.exists():
            assert coordinator.poll() is None and time.monotonic() < deadline
            time.sleep(0.1)
        config = json.loads(path.read_text())
        config["params"]["system_id"] = 2
        path.write_text(json.dumps(config))
        lift = subprocess.run([sys.executable, "-m", "bridge.runner", "--config", str(path), "--out-dir",
                               str(tmp_path / "lift")], capture_output=True, text=True, timeout=60, cwd=REPO)
        _, err = coordinator.communicate(timeout=60)
    finally:
        if coordinator.poll() is None:
            coordinator.kill()
            coordinator.wait()
    assert lift.returncode == 1
    assert lift.stderr.strip() == ("skyground participant lift: coordinator refused 'lift': 'lift' declares "
                                   "publishing on mav/2/in, which this run's scenario does not give it "
                                   "(other code or parameters on its host?)")
    assert coordinator.returncode == 1 and "participant(s) lift did not join within 6 s" in err
