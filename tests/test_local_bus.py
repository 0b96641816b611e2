"""The in-process bus gives the multi-process bus's outputs, byte for byte.

``lift`` (vehicle + mission, MAVLink both ways, CSV, tlog, PNG) and ``channel-relay`` (five
participants through the channel service) run once on each bus with the same seed; every
file they write must be identical, and so must every participant's summary.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bridge.local_bus import LocalBus
from bridge.scenario import apply_overrides, load
from conftest import SHARED_RUN_GROUPS, read_summary, run_cli


def _files(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file() and p.parts[len(out.parts)] != "logs" and p.name != "summary.json"}


def _participants(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())["participants"]


@pytest.mark.slow
@pytest.mark.parametrize("name, duration", [pytest.param("lift", "21", marks=pytest.mark.xdist_group(SHARED_RUN_GROUPS["lift_bus_run"])),
                                            ("channel-relay", "8")])
def test_in_process_and_multi_process_outputs_are_byte_identical(name, duration, tmp_path, request):
    if name == "lift":
        # the whole 21 s lift on each bus: the runs other modules judge too (conftest.py)
        bus, local = request.getfixturevalue("lift_bus_run")[0], request.getfixturevalue("lift_in_process_run")[0]
        assert read_summary(local)["steps"] == read_summary(bus)["steps"] == round(float(duration) / 0.01)
    else:
        bus, local = tmp_path / "bus", tmp_path / "local"
        for out, extra in ((bus, ()), (local, ("--in-process",))):
            result = run_cli("run", name, "--duration", duration, "--out", str(out), "--no-progress", *extra,
                             timeout=240)
            assert result.returncode == 0, result.stderr
    bus_files, local_files = _files(bus), _files(local)
    assert sorted(bus_files) == sorted(local_files)
    assert any(f.endswith(".csv") for f in bus_files)
    differing = [f for f in bus_files if bus_files[f] != local_files[f]]
    assert not differing, f"files differ between the buses: {differing}"
    assert _participants(bus) == _participants(local)
    summary = json.loads((local / "summary.json").read_text())
    assert summary["barrier"]["mode"] == "in-process" and summary["completed"]


def test_in_process_delivers_step_k_at_step_k_plus_1(tmp_path):
    """pingpong checks the contract itself: every message at the next step, in order."""
    scenario = apply_overrides(load("pingpong"), ["duration_s=0.5"])
    outcome = LocalBus(scenario, tmp_path).run()
    assert outcome.error is None and outcome.steps == 50
    entries = outcome.summary["participants"]
    sent = {name: entry["sent"] for name, entry in entries.items()}
    for entry in entries.values():  # everyone hears everyone (itself too), all of it
        assert entry["late"] == 0 and entry["out_of_order"] == 0
        assert entry["received"] == sent


def test_a_failing_participant_ends_the_run_naming_it_and_the_step(tmp_path):
    scenario = apply_overrides(load("pingpong"), ["duration_s=1", "alpha.burst=1"])
    bus = LocalBus(scenario, tmp_path)
    bus._mount()

    def broken(info, inbox):
        if info.step == 7:
            raise RuntimeError("boom")

    bus.mounted[0].participant.step = broken
    bus._mount = lambda: None
    outcome = bus.run()
    assert outcome.steps == 7
    assert outcome.error == f"participant {scenario.participants[0].name!r} failed at step 7: RuntimeError('boom')"
    assert json.loads((tmp_path / "summary.json").read_text())["completed"] is False
