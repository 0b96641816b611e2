"""Benchmarks of the data-mule tracking mission (Part A).

:func:`bench_particle_filter` times one update of the vectorised SIR filter
(Alg. 4.1-4.2, :class:`mission.datamule.particle_filter.ParticleFilter`) for N particles
beside the straightforward per-particle Python loop
(:func:`mission.datamule.particle_filter.particle_filter_loop`) in the same call, on the same
kind of measurements the ``optical-tracking`` run feeds it. :func:`run_bench` is the
``optical-tracking`` real-time factor on the multi-process bus beside the in-process bus
(:func:`bridge.bench_run.compare_buses`). Figures, not assertions:
``python -m mission.datamule.bench`` prints both (``... bench filter``: the filter only).
"""

from __future__ import annotations

import json
import math
import os
import statistics
import sys
import time

import numpy as np

from bridge.bench_run import compare_buses
from mission.datamule.particle_filter import (FilterConfig, ParticleFilter, initial_particles,
                                              particle_filter_loop)

SCENARIO = "optical-tracking"


def _measurements(config: FilterConfig, updates: int, rng: np.random.Generator):
    """A receiver on (4.12) seen from a transmitter 1.5 m beside it: (z_omega, z, p_tx) per update."""
    x, out, sig = np.array([0.0, 0.0, math.pi / 4]), [], math.sqrt(0.5)
    for k in range(updates):
        omega = 0.4 * math.sin(2 * math.pi * k * config.dt / 8.0)
        x = x + config.dt * np.array([config.speed * math.cos(x[2]), config.speed * math.sin(x[2]), omega])
        p_tx = np.array([x[0] + 1.0, x[1] - 1.0, 2.0])
        z = (math.hypot(x[0] - p_tx[0], x[1] - p_tx[1]) + sig * rng.standard_normal(),
             math.atan2(x[1] - p_tx[1], x[0] - p_tx[0]) + sig * rng.standard_normal())
        out.append((omega + sig * rng.standard_normal(), z, p_tx))
    return out


def bench_particle_filter(n: int = 2000, updates: int = 500, loop_updates: int = 20, repeats: int = 5,
                          seed: int = 0) -> dict:
    """Milliseconds per update of the vectorised filter and of the per-particle loop, N = ``n``.

    Each of ``repeats`` rounds runs ``updates`` vectorised updates and ``loop_updates``
    loop updates (the loop is ~100x slower) from the same prior over the same measurements
    and draws; the medians of the rounds' means are reported with every round.
    """
    config = FilterConfig(n=n, n_threshold=n / 2)
    rng = np.random.default_rng(seed)
    meas = _measurements(config, max(updates, loop_updates), rng)
    draws = [(rng.standard_normal(n), float(rng.random())) for _ in range(max(updates, loop_updates))]
    prior = initial_particles(config, meas[0][1], meas[0][2], math.pi / 4, 0.35, rng)
    vec, loop, resampled = [], [], 0
    for _ in range(repeats):
        pf = ParticleFilter(config, prior)
        start = time.perf_counter()
        for (z_w, z, p_tx), (noise, u1) in zip(meas[:updates], draws):
            pf.update(z_w, z, p_tx, noise, u1)
        vec.append((time.perf_counter() - start) / updates * 1e3)
        resampled = pf.resampled
        particles, weights = prior.tolist(), [1.0 / n] * n
        start = time.perf_counter()
        for (z_w, z, p_tx), (noise, u1) in zip(meas[:loop_updates], draws):
            particles, weights, _ = particle_filter_loop(particles, weights, config, z_w, z, p_tx, noise, u1)
        loop.append((time.perf_counter() - start) / loop_updates * 1e3)
    ms, loop_ms = statistics.median(vec), statistics.median(loop)
    return {
        "particles": n,
        "updates": updates,
        "loop_updates": loop_updates,
        "ms_per_update": round(ms, 4),
        "ms_per_update_runs": [round(v, 4) for v in vec],
        "loop_ms_per_update": round(loop_ms, 3),
        "loop_ms_per_update_runs": [round(v, 3) for v in loop],
        "speedup": round(loop_ms / ms, 1),
        "resampled_per_100_updates": round(100.0 * resampled / updates, 1),
        "target": {"ms_per_update": 1.0},
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }


def run_bench(scenario: str = SCENARIO, sim_s: float = 10.0, repeats: int = 3) -> dict:
    """``optical-tracking`` on both buses ``repeats`` times, alternated, and the filter figures."""
    report = compare_buses(scenario, sim_s, repeats, targets={"rtf": 1.0})
    report["particle_filter"] = bench_particle_filter()
    return report


def main(argv: list[str] | None = None) -> None:
    """``python -m mission.datamule.bench [filter]``: everything, or the filter figures only."""
    args = sys.argv[1:] if argv is None else argv
    report = {"particle_filter": bench_particle_filter()} if args[:1] == ["filter"] else run_bench()
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
