"""What a run leaves behind however it ends: stop signals, a bus that is not there, and a
``scenario.toml`` that reruns it byte for byte."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from bus_helpers import deterministic
from conftest import REPO, read_summary, run_cli, signalled_lift_run, skyground_processes


@pytest.mark.parametrize("sig, extra", [(signal.SIGTERM, ()), (signal.SIGHUP, ()),
                                         (signal.SIGTERM, ("--in-process",))])
@pytest.mark.slow
def test_stop_signal_writes_summary_and_leaves_no_process(tmp_path, monkeypatch, sig, extra):
    mark = f"stop-{os.getpid()}-{sig.name}-{len(extra)}"
    monkeypatch.setenv("SKYGROUND_TEST_MARK", mark)
    out = tmp_path / "run"
    result = signalled_lift_run(out, 200, (sig,), 0.0, *extra)  # 2 s simulated of the 21 s
    summary = read_summary(out)
    assert summary["completed"] is False and summary["stopped_by"] == sig.name, summary
    assert summary["error"] is None and 200 <= summary["steps"] < 2100
    assert result.returncode == 1, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1 and f"stopped by {sig.name}" in lines[0], result.stdout
    assert "Traceback" not in result.stderr
    # the participants' own summaries were collected at the stop step
    assert "lifted" in summary["participants"]["lift"]
    assert not skyground_processes(mark)


@pytest.mark.slow
def test_sigint_still_completes(tmp_path):
    out = tmp_path / "run"
    result = signalled_lift_run(out, 100, (signal.SIGINT,))
    summary = read_summary(out)
    assert result.returncode == 0, result.stderr
    assert summary["completed"] is True and summary["stopped_by"] == "SIGINT" and summary["stopped_by_user"]


def test_connect_to_missing_router_is_one_line_and_no_folder(tmp_path):
    out = tmp_path / "run"
    result = run_cli("run", "pingpong", "--connect", "tcp/127.0.0.1:9", "--out", str(out), timeout=60)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "tcp/127.0.0.1:9" in lines[0], result.stderr
    assert "ZError" not in result.stderr and "Traceback" not in result.stderr and ".rs:" not in lines[0]
    assert not out.exists()
    # so the same command can be run again once the router is up: no "output folder exists"
    again = run_cli("run", "pingpong", "--connect", "tcp/127.0.0.1:9", "--out", str(out), timeout=60)
    assert "exists" not in again.stderr


def _outputs(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.suffix in (".csv", ".tlog", ".toml")}


@pytest.mark.slow
def test_scenario_toml_reruns_byte_for_byte(tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    result = run_cli("run", "lift", "--out", str(first), "--no-progress", "--seed", "7",
                     "--duration", "6", "--set", "quad1.yaw_deg=10.0", timeout=180)
    assert result.returncode == 0, result.stderr
    written = tomllib.loads((first / "scenario.toml").read_text())
    assert written["seed"] == 7 and written["duration_s"] == 6.0
    quad = next(p for p in written["participants"] if p["name"] == "quad1")
    assert quad["params"]["yaw_deg"] == 10.0
    result = run_cli("run", str(first / "scenario.toml"), "--out", str(second), "--no-progress", timeout=180)
    assert result.returncode == 0, result.stderr
    a, b = _outputs(first), _outputs(second)
    assert {"quad1.csv", "lift.csv", "quad1.tlog", "scenario.toml"} <= set(a)
    assert a == b
    sa, sb = read_summary(first), read_summary(second)
    assert deterministic(sa) == deterministic(sb)
    assert sa["seed"] == 7 and sa["steps"] == 600


@pytest.mark.slow
def test_summary_records_software(tmp_path):
    out = tmp_path / "run"
    result = run_cli("run", "pingpong", "--out", str(out), "--no-progress", "--duration", "0.5")
    assert result.returncode == 0, result.stderr
    software = read_summary(out)["software"]
    assert software["python"] == ".".join(map(str, sys.version_info[:3]))
    import numpy
    from importlib.metadata import version
    versions = software["versions"]
    assert versions["numpy"] == numpy.__version__ and versions["eclipse-zenoh"] == version("eclipse-zenoh")
    assert versions["skyground"] == version("skyground")
    for name in ("pymavlink", "scipy", "fmpy"):
        assert versions[name] == version(name)
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    assert software["git_commit"].split("+")[0] == head
    assert "software" in read_summary(out)["nondeterministic_keys"]


def _tlog_stamps(path: Path) -> list[tuple[int, int, str]]:
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(path))
    out = []
    while (msg := log.recv_match()) is not None:
        out.append((round(msg._timestamp * 1e6), msg.get_srcSystem(), msg.get_type()))
    return out


@pytest.mark.slow
def test_tlog_epoch_wall_on_a_real_time_run(tmp_path):
    out = tmp_path / "run"
    before_us = time.time_ns() // 1000
    result = run_cli("run", "lift", "--out", str(out), "--no-progress", "--rtf", "1", "--duration", "1.5",
                     "--tlog-epoch", "wall", timeout=120)
    after_us = time.time_ns() // 1000
    assert result.returncode == 0, result.stderr
    records = _tlog_stamps(out / "quad1.tlog")
    first, last = records[0][0], records[-1][0]
    # sim time 0 is when the run was set up; the last record is ~1.5 s of real time later
    assert before_us <= first <= after_us and last <= after_us + 1_000_000
    assert 1.3e6 <= last - first <= 1.5e6
    epoch = tomllib.loads((out / "scenario.toml").read_text())["participants"][0]["params"]["mavlink"]["epoch_us"]
    assert before_us <= epoch <= first  # kept in scenario.toml: a rerun gives the same bytes


@pytest.mark.slow
def test_tlog_epoch_wall_needs_rtf_1_and_default_is_fixed(tmp_path):
    result = run_cli("run", "lift", "--out", str(tmp_path / "a"), "--tlog-epoch", "wall", "--duration", "1")
    assert result.returncode == 2 and "--rtf 1" in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "a").exists()
    from vehicles.mav.config import DEFAULT_EPOCH_US

    result = run_cli("run", "lift", "--out", str(tmp_path / "b"), "--no-progress", "--duration", "0.5")
    assert result.returncode == 0, result.stderr
    assert DEFAULT_EPOCH_US <= _tlog_stamps(tmp_path / "b" / "quad1.tlog")[0][0] <= DEFAULT_EPOCH_US + 20_000
