"""Timing of the channel, for ``skyground bench channel``: ratios against a same-run baseline.

Three figures per radio count, all measured in this process in the same run:

- ``ms_per_step``: one full step of the channel service in-process (decode N
  ``state/*`` messages, RF all pairs x 4 x 4 antennas with shadowing, diversity,
  aggregate, graph, encode N ``net/rss/*`` tables and ``net/graph``, traffic engine);
- ``model_ms_per_step``: :func:`channel.measurement.measure_rf` alone;
- ``baseline_ms_per_step``: the same RF model written the naive way, a Python loop per
  node pair and antenna pair (:func:`naive_rf`), only for counts <= ``baseline_max``
  (it needs seconds per step beyond); ``speedup`` = baseline / service.

Measured times are benchmark outputs, never simulation inputs.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from bridge.participant import StepInfo, in_process
from bridge.schemas.clock import Message
from bridge.schemas.keys import state as state_key
from bridge.schemas.state import BodyKind, BodyState
from channel.antenna import RadioBatch, antenna_geometry
from channel.measurement import measure_rf
from channel.params import AntennaParams, RfParams, load_antenna, load_rf


def measure(n_radios: int, steps: int = 50, seed: int = 0) -> float:
    """Median wall-clock seconds per step of :func:`channel.measurement.measure_rf`.

    Half of the radios are ``"quad4"`` (random yaw), half ``"omni"``, in a 20 m cube;
    shadowing is the Table 3.1 sigma.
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


def naive_rf(positions: np.ndarray, yaw: np.ndarray, kinds: tuple[str, ...], rf: RfParams,
             antenna: AntennaParams, chi: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The RF model of :func:`measure_rf` written as a per-pair Python loop (the baseline).

    Returns the per-antenna RSS (N, N, 4) and the connectivity matrix (N, N).
    """
    n = len(kinds)
    geometry = antenna_geometry(RadioBatch.level(positions, kinds, yaw), antenna)
    lam, d_o, alpha = rf.wavelength_m, rf.reference_distance_m, rf.path_loss_exponent
    p_o = 20.0 * math.log10(4.0 * math.pi * d_o / lam)
    theta_3db = math.radians(antenna.main_lobe_deg)

    def gain(i: int, k: int, toward: np.ndarray) -> float:
        if kinds[i] != "quad4":
            return rf.omni_gain_db
        b = geometry.boresights[i, k]
        c = sum(b[x] * toward[x] for x in range(3))
        theta = math.acos(max(-1.0, min(1.0, c)))
        return antenna.peak_gain_dbi - min(12.0 * (theta / theta_3db) ** 2, antenna.max_attenuation_db)

    rss = np.full((n, n, 4), -np.inf)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            for k in range(4):
                best = -math.inf
                for m in range(4):
                    delta = geometry.positions[j, m] - geometry.positions[i, k]
                    d = max(math.sqrt(sum(x * x for x in delta)), lam / (4.0 * math.pi))
                    u = delta / d
                    slope = 20.0 if d <= d_o else 10.0 * alpha
                    value = (rf.tx_power_dbw + gain(i, k, u) + gain(j, m, -u)
                             - (p_o + slope * math.log10(d / d_o)))
                    if chi is not None:
                        value += float(chi[i, k, j, m])
                    best = max(best, value)
                rss[i, j, k] = best
    pair = rss.max(axis=2)
    c = np.zeros((n, n), np.int8)
    for i in range(n):
        for j in range(n):
            c[i, j] = int(i != j and pair[i, j] >= rf.rss_threshold_db and pair[j, i] >= rf.rss_threshold_db)
    return rss, c


def _states(rng: np.random.Generator, positions: np.ndarray, t_us: int) -> list[Message]:
    out = []
    for i, p in enumerate(positions):
        kind = BodyKind.QUADROTOR if i % 2 == 0 else BodyKind.ROVER
        yaw = rng.uniform(-np.pi, np.pi)
        q = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        out.append(Message(f"n{i}", 0, state_key(f"n{i}"), BodyState(kind, t_us, p, attitude_q=q).encode()))
    return out


def service_step_seconds(n_radios: int, steps: int = 30, seed: int = 0) -> tuple[float, int]:
    """Median seconds per in-process service step, and bytes published per step."""
    from channel import service

    rng = np.random.default_rng(seed)
    params = {"nodes": [f"n{i}" for i in range(n_radios)], "shadowing": "temporal"}
    with tempfile.TemporaryDirectory() as folder:
        svc = in_process(service, "channel", params, Path(folder))
        try:
            positions = rng.uniform(0.0, 20.0, (n_radios, 3))
            times, nbytes = np.empty(steps), 0
            for step in range(steps + 1):
                positions += rng.normal(0.0, 0.01, positions.shape)
                messages = _states(rng, positions, step * 10_000)
                start = time.perf_counter()
                svc.step(StepInfo(step, step * 10_000, 10_000), messages)  # routing and decoding included
                elapsed = time.perf_counter() - start
                published = svc.context.take_outbox()[2]
                svc.context.run_deferred()
                if step:  # step 0 is the warm-up
                    times[step - 1] = elapsed
                    nbytes = sum(len(p) for _, _, p in published)
        finally:
            svc.close()
    return float(np.median(times)), nbytes


def naive_seconds(n_radios: int, steps: int = 3, seed: int = 0) -> float:
    """Median seconds per step of :func:`naive_rf` with a fresh shadowing draw."""
    from channel.shadowing import draw_shadowing

    rng = np.random.default_rng(seed)
    kinds = tuple("quad4" if i % 2 == 0 else "omni" for i in range(n_radios))
    rf, antenna = load_rf("rf_table_3_1"), load_antenna()
    positions = rng.uniform(0.0, 20.0, (n_radios, 3))
    yaw = rng.uniform(-np.pi, np.pi, n_radios)
    times = np.empty(steps)
    for step in range(steps):
        start = time.perf_counter()
        chi = draw_shadowing(rng, np.array([k == "quad4" for k in kinds]), rf.shadowing_sigma_db)
        naive_rf(positions, yaw, kinds, rf, antenna, chi)
        times[step] = time.perf_counter() - start
    return float(np.median(times))


def run_bench(counts: list[int], steps: int = 30, baseline_max: int = 50) -> dict:
    """Per radio count: service, model and naive-baseline ms per step (see module doc)."""
    report: dict = {"counts": {}, "baseline": "naive per-pair Python loop of the same RF model"}
    for n in counts:
        service_s, nbytes = service_step_seconds(n, steps if n <= 100 else max(5, steps // 3))
        model_s = measure(n, steps if n <= 100 else max(5, steps // 3))
        row = {"ms_per_step": service_s * 1e3, "model_ms_per_step": model_s * 1e3,
               "bytes_published_per_step": nbytes, "baseline_ms_per_step": None, "speedup": None}
        if n <= baseline_max:
            base_s = naive_seconds(n, 3 if n <= 20 else 1)
            row["baseline_ms_per_step"] = base_s * 1e3
            row["speedup"] = base_s / service_s
        report["counts"][str(n)] = row
    return report


if __name__ == "__main__":
    import json

    print(json.dumps(run_bench([10, 50, 200]), indent=2))
