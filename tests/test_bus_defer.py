"""ParticipantContext.defer: file output after the done, complete at the end of a run."""

from __future__ import annotations

import pytest

from bridge.participant import ParticipantContext, StepInfo, in_process
from conftest import read_summary, run_cli
from vehicles import quadrotor_participant


def test_deferred_work_runs_once_in_order_including_work_it_defers(tmp_path):
    context = ParticipantContext(name="p", params={}, seed=0, step_us=10_000, out_dir=tmp_path)
    seen = []
    context.defer(lambda: seen.append(1))
    context.defer(lambda: (seen.append(2), context.defer(lambda: seen.append(3))))
    assert seen == []
    context.run_deferred()
    assert seen == [1, 2, 3]
    context.run_deferred()
    assert seen == [1, 2, 3]


def _one_step(folder, run_deferred):
    vehicle = in_process(quadrotor_participant, "quad1", {"position": [0.0, 0.0, 0.0]}, folder)
    try:
        vehicle.step(StepInfo(0, 0, 10_000), [])
        vehicle.context.take_outbox()
        if run_deferred:
            vehicle.context.run_deferred()
    finally:
        vehicle.close()
    lines = [line for line in (folder / "quad1.csv").read_text().splitlines() if line]
    return len(lines), (folder / "quad1.tlog").stat().st_size


def test_vehicle_csv_and_tlog_rows_wait_for_run_deferred(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    assert _one_step(tmp_path / "a", run_deferred=False) == (1, 0)  # the CSV header only
    rows, tlog_bytes = _one_step(tmp_path / "b", run_deferred=True)
    assert rows == 2 and tlog_bytes > 0


@pytest.mark.usefixtures("no_leftover_processes")
@pytest.mark.slow
def test_bus_run_writes_every_deferred_row(tmp_path):
    out = tmp_path / "run"
    result = run_cli("run", "lift", "--duration", "1", "--out", str(out), "--no-progress", timeout=120.0)
    assert result.returncode == 0, result.stderr
    steps = read_summary(out)["steps"]
    lines = (out / "quad1.csv").read_text().splitlines()
    assert len(lines) == steps + 1  # header + one row per step, the last one included
    assert float(lines[-1].split(",")[0]) == pytest.approx(steps * 0.01)
