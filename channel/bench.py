"""Timing of the full RF measurement update, for ``skyground bench channel``."""

from __future__ import annotations

import time

import numpy as np

from channel.antenna import RadioBatch
from channel.measurement import measure_rf
from channel.params import load_antenna, load_rf


def measure(n_radios: int, steps: int = 50, seed: int = 0) -> float:
    """Median wall-clock seconds per step of :func:`channel.measurement.measure_rf`.

    Half of the radios are ``"quad4"`` (random attitude), half ``"omni"``, in a
    20 m cube; shadowing is the Table 3.1 sigma. The measured time is a benchmark output,
    never an input to a simulation. The median keeps other processes' load out.
    """
    rng = np.random.default_rng(seed)
    kinds = tuple("quad4" if i % 2 == 0 else "omni" for i in range(n_radios))
    radios = RadioBatch.level(rng.uniform(0.0, 20.0, (n_radios, 3)), kinds,
                              rng.uniform(-np.pi, np.pi, n_radios))
    rf, antenna = load_rf("rf_table_3_1"), load_antenna()
    chi = measure_rf(radios, rf, antenna, rng).shadowing_db  # warm-up
    times = np.empty(steps)
    for step in range(steps):
        start = time.perf_counter()
        chi = measure_rf(radios, rf, antenna, rng, chi, 0.9).shadowing_db
        times[step] = time.perf_counter() - start
    return float(np.median(times))


if __name__ == "__main__":
    for n in (10, 50, 200):
        print(f"{n:4d} radios: {measure(n, 20 if n > 100 else 100) * 1e3:8.3f} ms/step")
