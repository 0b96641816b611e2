"""`bench missions`' per-bus figures from a run's summary.json: CPU per simulated second
from the participants' counters, memory per process, medians over the runs."""

from __future__ import annotations

import pytest

from bridge.bench_run import BusSamples, TimedRun, bus_figures


def _run(rtf: float, step_us: float, with_process: bool) -> TimedRun:
    cpu = {"steps": 1000, "step_us": step_us, "deferred_us": 100.0}  # 1000 steps of 10 ms: 10 s
    if with_process:
        cpu.update(process_cpu_s=4.0, max_rss_mb=80.0)
    else:
        cpu["max_rss_mb"] = 120.0
    return TimedRun({"sim_time_s": 10.0, "rtf": rtf, "startup_s": 1.5, "cpu": {"quad": cpu}},
                    wall_s=8.0, command_cpu_s=12.0)


def test_multi_process_figures_per_participant_process():
    figures = bus_figures(_run(2.0, 900.0, with_process=True))
    quad = figures["participants"]["quad"]
    # (900 + 100) us a step over 1000 steps = 1 s of CPU for 10 s simulated
    assert quad["cpu_s_per_sim_s"] == pytest.approx(0.1)
    assert quad["process_cpu_s_per_sim_s"] == pytest.approx(0.4) and quad["max_rss_mb"] == 80.0
    assert figures["command_cpu_s_per_sim_s"] == pytest.approx(1.2) and "max_rss_mb" not in figures


def test_in_process_figures_give_the_one_process_and_medians_over_runs():
    samples = BusSamples()
    for rtf, step_us in ((1.0, 400.0), (3.0, 1900.0), (2.0, 900.0)):
        samples.add(_run(rtf, step_us, with_process=False))
    report = samples.report()
    assert report["rtf"] == 2.0 and report["rtf_runs"] == [1.0, 3.0, 2.0]
    assert report["max_rss_mb"] == 120.0
    assert report["participants"]["quad"] == {"cpu_s_per_sim_s": pytest.approx(0.1)}
