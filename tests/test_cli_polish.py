"""The command's finish: show, link input checks, the result line, progress lines, plot's
default folder, gcs-demo's endpoints."""

from __future__ import annotations

import io
import json
import tomllib

import pytest

from bridge import scenario as scenarios
from bridge.launcher import ProgressLines
from conftest import run_cli


def test_show_prints_the_bundled_file_as_is():
    result = run_cli("show", "lift")
    assert result.returncode == 0, result.stderr
    path = scenarios.bundled_scenarios()["lift"]
    assert result.stdout == path.read_text()
    assert tomllib.loads(result.stdout)["participants"]


def test_show_unknown_scenario_is_one_line():
    result = run_cli("show", "no-such-scenario")
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert "Traceback" not in result.stderr and not result.stdout


@pytest.mark.parametrize("args, option", [
    (("optical", "--bitrate", "0"), "--bitrate"),
    (("optical", "--bitrate=-1e6",), "--bitrate"),
    (("optical", "--bitrate", "nan"), "--bitrate"),
    (("optical", "--bitrate", "inf"), "--bitrate"),
    (("optical", "--bitrate", "1e7", "--ber", "0"), "--ber"),
    (("optical", "--bitrate", "1e7", "--ber", "1"), "--ber"),
    (("optical", "--bitrate", "1e7", "--ber", "1.5"), "--ber"),
    (("optical", "--bitrate", "1e7", "--pointing-error-deg=-5"), "--pointing-error-deg"),
    (("optical", "--bitrate", "1e7", "--tx-power-w", "0"), "tx_power_w"),
    (("optical", "--bitrate", "1e7", "--tx-power-w", "inf"), "--tx-power-w"),
    (("optical", "--bitrate", "1e7", "--tx-power-w=-2"), "tx_power_w"),
    (("rf", "--distance", "0"), "--distance"),
    (("rf", "--distance=-3",), "--distance"),
    (("rf", "--distance", "inf"), "--distance"),
    (("rf", "--distance", "3", "--g-tx-db", "nan"), "--g-tx-db"),
    (("rf", "--distance", "3", "--tx-power-dbw", "nan"), "--tx-power-dbw"),
])
def test_link_refuses_non_physical_inputs(args, option, cli_here):
    # the CLI's main() in this process; the real command is the test below
    result = cli_here("link", *args)
    assert result.returncode == 2, result.stdout
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and option in lines[0], result.stderr
    assert not result.stdout


def test_link_refusal_through_the_real_command_is_one_line():
    result = run_cli("link", "optical", "--bitrate", "1e7", "--ber", "1.5")
    assert result.returncode == 2, result.stdout
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "--ber" in lines[0], result.stderr
    assert not result.stdout


def _strict_json(text: str) -> dict:
    def refuse(constant):
        raise AssertionError(f"{constant} in the JSON")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("args", [
    ("optical", "--bitrate", "10e6", "--pointing-error-deg", "25"),
    ("optical", "--bitrate", "10e6", "--pointing-error-deg", "89.9"),
    ("optical", "--bitrate", "1e30"),
    ("rf", "--distance", "3"),
    ("rf", "--distance", "1e-9"),
])
def test_link_never_prints_nan_or_infinity(args, request):
    # the last case through the real command, the others through main() in this process
    real = args == ("rf", "--distance", "1e-9")
    result = run_cli("link", *args) if real else request.getfixturevalue("cli_here")("link", *args)
    if result.returncode == 0:
        values = _strict_json(result.stdout)
        assert all(v == v for v in values.values() if isinstance(v, float))
    else:  # a result that is not finite is refused in one line
        assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
        assert not result.stdout


@pytest.mark.slow
def test_lift_ends_with_its_result(lift_in_process_run):
    folder, result = lift_in_process_run   # run lift --in-process --no-progress, shared (conftest.py)
    assert result.returncode == 0, result.stderr
    summary = json.loads((folder / "summary.json").read_text())
    t_lifted = summary["participants"]["lift"]["t_lifted_s"]
    (line,) = result.stdout.strip().splitlines()
    assert line.endswith(f": lifted at {t_lifted:g} s")


def test_progress_lines_for_logs():
    scenario = scenarios.load("pingpong")
    stream = io.StringIO()
    lines = ProgressLines(scenario, stream, every_s=10.0)
    for step, wall in ((10, 1.0), (100, 9.9), (200, 10.0), (300, 15.0), (400, 20.5)):
        lines(step, wall)
    text = stream.getvalue()
    assert "\r" not in text
    assert text.splitlines() == [
        f"skyground: sim 2.00/{scenario.duration_s:.2f} s, wall 10 s, rtf 0.20x",
        f"skyground: sim 4.00/{scenario.duration_s:.2f} s, wall 20 s, rtf 0.20x",
    ]


@pytest.mark.slow
def test_plot_writes_under_runs_by_default(tmp_path):
    result = run_cli("plot", "channel", cwd=tmp_path, timeout=180)
    assert result.returncode == 0, result.stderr
    written = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.png"))
    assert written and all(p.startswith("runs/plots/") for p in written)


@pytest.mark.slow
def test_gcs_demo_prints_its_endpoints_first(tmp_path):
    result = run_cli("run", "gcs-demo", "--out", str(tmp_path / "run"), "--duration", "0.2", "--no-progress",
                     "--set", "udp.gcs_local_port=28570", "--set", "udp.api_local_port=28580", timeout=60)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert lines[0].startswith("udp: vehicle 1: GCS link udp 127.0.0.1:28570 -> 127.0.0.1:14550")
    assert "API link udp 127.0.0.1:28581 -> 127.0.0.1:14541" in lines[1]
    assert len(lines) == 3
