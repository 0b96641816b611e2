"""`skyground bench missions`: the lift runs really happen on both paths and in process.

The bench runs at a tiny size through :func:`mission.lift.bench.run_bench` (the command's
``--sim-s``; 21 s per run and five runs per repeat by default).
"""

from __future__ import annotations

import json

import pytest

from conftest import run_cli
from mission.lift.bench import run_bench

pytestmark = [pytest.mark.bench, pytest.mark.usefixtures("no_leftover_processes")]
SIM_S = 1.0


@pytest.mark.slow
def test_bench_missions_reports_the_bus_beside_both_baselines():
    lift = run_bench(sim_s=SIM_S, repeats=2)
    json.dumps(lift)  # what the command prints
    # two participants: the mission and its vehicle run under the one-hop barrier
    assert lift["barrier"] == "one-hop"
    # lift flies the lab profile; the same run on ideal is measured beside it
    assert lift["realism"] == "lab"
    assert lift["realism_over_ideal"] == pytest.approx(lift["rtf"] / lift["ideal_rtf"], rel=1e-2)
    for key in ("rtf_runs", "ideal_runs", "fmu_runs", "baseline_tick_path_runs", "baseline_in_process_runs"):
        assert len(lift[key]) == 2 and all(rtf > 0.5 for rtf in lift[key]), lift
    assert lift["rtf"] == pytest.approx(sum(lift["rtf_runs"]) / 2)  # median of two
    assert lift["bus_over_in_process"] == pytest.approx(lift["rtf"] / lift["baseline_in_process_rtf"], rel=1e-2)
    # the equal-work pair burns what each lift participant's step cost in the bus run
    assert set(lift["participants_step_cpu_us"]) == {"lift", "quad1"}
    assert all(50 < us < 10_000 for us in lift["participants_step_cpu_us"].values()), lift
    assert len(lift["baseline_equal_work_pair_runs"]) == 2
    assert all(rtf > 0.5 for rtf in lift["baseline_equal_work_pair_runs"]), lift
    assert lift["bus_over_equal_work_pair"] == pytest.approx(
        lift["rtf"] / lift["baseline_equal_work_pair_rtf"], rel=1e-2)
    # per bus and profile: rtf, CPU per simulated second per participant, peak memory per process
    for buses in (lift["buses"], lift["ideal_buses"]):
        multi, single = buses["multi_process"], buses["in_process"]
        assert len(multi["rtf_runs"]) == len(single["rtf_runs"]) == 2
        assert set(multi["participants"]) == set(single["participants"]) == {"lift", "quad1"}
        for row in multi["participants"].values():
            # the process holds its participant's thread and zenoh's
            assert 0.005 < row["cpu_s_per_sim_s"] <= row["process_cpu_s_per_sim_s"] + 0.01, multi
            assert 20 < row["max_rss_mb"] < 1000, multi
        assert 20 < single["max_rss_mb"] < 1000 and single["command_cpu_s_per_sim_s"] > 0, single
    assert lift["rtf"] == lift["buses"]["multi_process"]["rtf"]
    assert lift["ideal_rtf"] == lift["ideal_buses"]["multi_process"]["rtf"]


def test_bench_missions_refuses_zero_repeats_and_durations():
    result = run_cli("bench", "missions", "--repeats", "0")
    assert result.returncode == 2 and "--repeats must be >= 1" in result.stderr
    result = run_cli("bench", "missions", "--sim-s", "0")
    assert result.returncode == 2 and "--sim-s must be > 0" in result.stderr
