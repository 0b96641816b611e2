"""The vehicles benchmark runs what it claims: N armed quadrotors climbing, on the bus and
in-process (its figures are printed by ``skyground bench vehicles``, not asserted)."""

from __future__ import annotations

import pytest

from vehicles.bench import run_bench

pytestmark = [pytest.mark.slow, pytest.mark.bench, pytest.mark.usefixtures("no_leftover_processes")]


def test_bench_flies_every_vehicle_on_the_bus_and_reports_both_rates():
    report = run_bench(counts=(3,), sim_s=2.0)
    row = report["counts"]["3"]
    # thrust 0.38 vs hover 0.3617 (Table 4.4 mass / max thrust): ~0.5 m/s^2 up from 0.2 s,
    # so about 0.8 m at 2 s: every vehicle armed, went OFFBOARD and climbed
    assert row["flying"] == 3
    assert row["bus_rtf"] > 0 and row["inprocess_rtf"] > 0
    assert row["ratio"] == pytest.approx(row["bus_rtf"] / row["inprocess_rtf"], rel=1e-2)
    # the vehicle process's own figures: its step thread inside its process's CPU, its peak memory
    assert 0.01 < row["vehicle_cpu_s_per_sim_s"] <= row["vehicle_process_cpu_s_per_sim_s"] + 0.01, row
    assert 20 < row["vehicle_process_max_rss_mb"] < 1000, row
