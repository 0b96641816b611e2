"""Benchmark of the lift mission: real-time factor on the bus against two baselines.

``run_bench()`` runs the bundled ``lift`` scenario as real processes over zenoh (the
``skyground run`` command, in a temporary folder) and, in the same call and alternated
with it, three baselines: the same scenario on the tick path (``bus.barrier = "tick"``, the
protocol without the one-hop barrier, docs/bus.md); the identical closed loop in one
process without the bus (:mod:`mission.lift.harness`); and the bundled ``bus-floor-pair``
with each of its two participants burning, as a busy loop, the CPU per step that the
corresponding ``lift`` participant's step took in the bus run just before (``cpu`` of its
summary.json): the rtf the bus gives any pair of participants of lift's per-step cost.
The scenario flies its own realism profile (``lab`` for ``lift``); the same bus run with
the vehicle on ``ideal`` is measured beside it, so the cost of the noise and disturbance
models shows as ``realism_over_ideal``; and ``lift-fmu`` (the same mission with the vehicle's
physics inside its FMU, docs/fmi.md) as ``fmu_rtf`` and ``fmu_over_native``. Both profiles
also run on the in-process bus (``skyground run --in-process``), and ``buses`` and
``ideal_buses`` give each bus's rtf, CPU per participant and peak memory per process
(:class:`bridge.bench_run.BusSamples`). Each is measured ``repeats`` times; the medians are
reported with every sample, since on a shared two-core VM run-to-run scatter is +-20 %.
Figures, not assertions:
``python -m mission.lift.bench`` prints them.
"""

from __future__ import annotations

import json
import os
import statistics
import time

from bridge.bench_run import BusSamples, TimedRun, timed_run
from mission.lift.harness import HarnessSetup, run_closed_loop


PAIR_SCENARIO = "bus-floor-pair"
PAIR_NAMES = ("alpha", "bravo")


def _bus_run(scenario: str, sim_s: float, barrier: str, *options: str) -> TimedRun:
    """One ``skyground run`` with the barrier and ``--set`` overrides (``options`` may add
    ``--in-process``, where the barrier is moot)."""
    sets = [arg for value in (f"bus.barrier={barrier}", *options)
            for arg in ((value,) if value.startswith("--") else ("--set", value))]
    return timed_run(scenario, sim_s, *sets, timeout_s=600.0)


def run_bench(scenario: str = "lift", experiment: str = "exp1", sim_s: float = 21.0,
              repeats: int = 3, vehicle: str = "quad1") -> dict:
    """Measure ``scenario`` on the bus and the baselines ``repeats`` times; the figures.

    ``buses`` and ``ideal_buses``: the scenario's realism profile and ``ideal`` on the
    multi-process and the in-process bus (:class:`bridge.bench_run.BusSamples`).
    """
    buses = {"multi_process": BusSamples(), "in_process": BusSamples()}
    ideal_buses = {"multi_process": BusSamples(), "in_process": BusSamples()}
    tick, local, pair, fmu = [], [], [], []
    realism = "ideal"
    step_cpu: dict[str, list[float]] = {}
    deferred_cpu: dict[str, list[float]] = {}
    mode = "tick"
    ideal = f"{vehicle}.realism=ideal"
    for _ in range(repeats):
        run = _bus_run(scenario, sim_s, "auto")
        buses["multi_process"].add(run)
        summary = run.summary
        mode = summary.get("barrier", {}).get("mode", "tick")
        realism = summary["participants"][vehicle]["vehicles"][vehicle].get("realism", "ideal")
        ideal_buses["multi_process"].add(_bus_run(scenario, sim_s, "auto", ideal))
        buses["in_process"].add(_bus_run(scenario, sim_s, "auto", "--in-process"))
        ideal_buses["in_process"].add(_bus_run(scenario, sim_s, "auto", ideal, "--in-process"))
        if scenario == "lift":
            fmu.append(float(_bus_run("lift-fmu", sim_s, "auto").summary["rtf"]))
        cpu = summary["cpu"]
        for name, figures in cpu.items():
            step_cpu.setdefault(name, []).append(figures["step_us"])
            deferred_cpu.setdefault(name, []).append(figures["deferred_us"])
        work = [round(cpu[name]["step_us"]) for name in sorted(cpu)]
        if len(work) == len(PAIR_NAMES):
            sets = (f"{who}.work_us={us}" for who, us in zip(PAIR_NAMES, work))
            pair.append(float(_bus_run(PAIR_SCENARIO, sim_s, "auto", *sets).summary["rtf"]))
        tick.append(float(_bus_run(scenario, sim_s, "tick").summary["rtf"]))
        start = time.perf_counter()
        run_closed_loop(experiment, HarnessSetup(duration_s=sim_s))
        local.append(round(sim_s / (time.perf_counter() - start), 3))
    measured = {bus: samples.report() for bus, samples in buses.items()}
    measured_ideal = {bus: samples.report() for bus, samples in ideal_buses.items()}
    rtf, rtf_ideal = measured["multi_process"]["rtf"], measured_ideal["multi_process"]["rtf"]
    rtf_tick, rtf_local = statistics.median(tick), statistics.median(local)
    return {
        "scenario": scenario,
        "sim_time_s": sim_s,
        "realism": realism,
        "rtf": rtf,
        "rtf_runs": measured["multi_process"]["rtf_runs"],
        "ideal_rtf": rtf_ideal,
        "ideal_runs": measured_ideal["multi_process"]["rtf_runs"],
        "realism_over_ideal": round(rtf / rtf_ideal, 3),
        "in_process_rtf": measured["in_process"]["rtf"],
        "ideal_in_process_rtf": measured_ideal["in_process"]["rtf"],
        "fmu_rtf": statistics.median(fmu) if fmu else None,
        "fmu_runs": fmu,
        "fmu_over_native": round(statistics.median(fmu) / rtf, 3) if fmu else None,
        "barrier": mode,
        "bus_startup_s": measured["multi_process"]["startup_s"],
        "command_wall_time_s": measured["multi_process"]["command_wall_time_s"],
        "baseline_tick_path_rtf": rtf_tick,
        "baseline_tick_path_runs": tick,
        "baseline_in_process_rtf": rtf_local,
        "baseline_in_process_runs": local,
        "bus_over_in_process": round(rtf / rtf_local, 3),
        "participants_step_cpu_us": {name: statistics.median(v) for name, v in step_cpu.items()},
        "participants_deferred_cpu_us": {name: statistics.median(v) for name, v in deferred_cpu.items()},
        "baseline_equal_work_pair_rtf": statistics.median(pair) if pair else None,
        "baseline_equal_work_pair_runs": pair,
        "bus_over_equal_work_pair": round(rtf / statistics.median(pair), 3) if pair else None,
        "buses": measured,
        "ideal_buses": measured_ideal,
        "repeats": repeats,
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }


def main() -> None:
    print(json.dumps(run_bench(), indent=2))


if __name__ == "__main__":
    main()
