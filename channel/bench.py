"""Timing of the channel, for ``skyground bench channel``: ratios against a same-run baseline.

Three figures per radio count, all measured in this process in the same run:

- ``ms_per_step``: one full step of the channel service in-process (decode N
  ``state/*`` messages, RF all pairs x 4 x 4 antennas with shadowing, diversity,
  aggregate, graph, encode N ``net/rss/*`` tables and ``net/graph``, traffic engine);
- ``model_ms_per_step``: :func:`channel.measurement.measure_rf` alone;
- ``baseline_ms_per_step``: the same RF model written the naive way, a Python loop per
  node pair and antenna pair (:func:`naive_rf`), only for counts <= ``baseline_max``
  (it needs seconds per step beyond); ``speedup`` = baseline / service.

These rows keep the 20 m cube of every count, where every radio hears most others. The
``cutoff`` section measures the sensitivity cutoff (decision 22, :mod:`channel.cutoff`)
on a field that grows with the count (:func:`field_layout`, a fixed number of radios per
m^2): the model with the cutoff at every count, the full model up to ``full_max``, the
service with the cutoff, and at ``full_max`` radios the cutoff's effect against the full
model on one shadowing realisation (:func:`cutoff_effect`).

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


FIELD_DENSITY_PER_M2 = 0.01
"""Radios per m^2 of :func:`field_layout`: one per 10 m x 10 m, 20 m of altitude."""
CUTOFF_SIGMAS = 5.0
"""k of the benchmarked cutoff: a cut pair is above v with probability <= 16 Q(5) = 4.6e-6."""


def cube_layout(rng: np.random.Generator, n_radios: int) -> np.ndarray:
    """Positions uniform in a 20 m cube, m, (N, 3)."""
    return rng.uniform(0.0, 20.0, (n_radios, 3))


def field_layout(rng: np.random.Generator, n_radios: int,
                 density_per_m2: float = FIELD_DENSITY_PER_M2) -> np.ndarray:
    """Positions uniform over a square of N / density m^2, altitude 0-20 m, m, (N, 3)."""
    side = math.sqrt(n_radios / density_per_m2)
    return np.column_stack([rng.uniform(0.0, side, (n_radios, 2)), rng.uniform(0.0, 20.0, n_radios)])


def _radios(rng: np.random.Generator, positions: np.ndarray) -> RadioBatch:
    """Half ``"quad4"`` (even indices, random yaw), half ``"omni"``."""
    n = positions.shape[0]
    kinds = tuple("quad4" if i % 2 == 0 else "omni" for i in range(n))
    return RadioBatch.level(positions, kinds, rng.uniform(-np.pi, np.pi, n))


def measure(n_radios: int, steps: int = 50, seed: int = 0, layout=cube_layout,
            cutoff_sigmas: float = math.inf) -> float:
    """Median wall-clock seconds per step of :func:`channel.measurement.measure_rf`.

    Half of the radios are ``"quad4"`` (random yaw), half ``"omni"``, placed by
    ``layout`` (default a 20 m cube); shadowing is the Table 3.1 sigma, temporally
    correlated (rho = 0.9); ``cutoff_sigmas`` finite: with the cutoff.
    """
    rng = np.random.default_rng(seed)
    radios = _radios(rng, layout(rng, n_radios))
    rf, antenna = load_rf("rf_table_3_1", cutoff_sigmas=cutoff_sigmas), load_antenna()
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


def service_step_seconds(n_radios: int, steps: int = 30, seed: int = 0, layout=cube_layout,
                         cutoff_sigmas: float = math.inf) -> tuple[float, int]:
    """Median seconds per in-process service step, and bytes published per step."""
    from channel import service

    rng = np.random.default_rng(seed)
    params = {"nodes": [f"n{i}" for i in range(n_radios)], "shadowing": "temporal"}
    if math.isfinite(cutoff_sigmas):
        params["rf_overrides"] = {"cutoff_sigmas": cutoff_sigmas}
    with tempfile.TemporaryDirectory() as folder:
        svc = in_process(service, "channel", params, Path(folder))
        try:
            positions = layout(rng, n_radios)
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


def cutoff_effect(n_radios: int, seed: int = 0, cutoff_sigmas: float = CUTOFF_SIGMAS) -> dict:
    """The cutoff against the full model on one field layout and one shadowing realisation.

    The full model draws chi on every antenna pair; the cutoff reads the same chi on the
    pairs it keeps (:meth:`channel.cutoff.PairShadowing.from_distinct`, frozen). Reports
    the pairs kept, the largest RSS difference on them, the largest full-model RSS of a
    cut pair, the links lost and gained, the connectivity index (3.24) and the components
    of both, and the bound on the expected links lost per step.
    """
    from channel.cutoff import PairShadowing, above_threshold_bound, cutoff_distances

    rng = np.random.default_rng(seed)
    radios = _radios(rng, field_layout(rng, n_radios))
    rf, antenna = load_rf("rf_table_3_1"), load_antenna()
    chi = measure_rf(radios, rf, antenna, rng).shadowing_db
    full = measure_rf(radios, rf, antenna, rng, chi, 1.0)
    cut = measure_rf(radios, load_rf("rf_table_3_1", cutoff_sigmas=cutoff_sigmas), antenna, rng,
                     PairShadowing.from_distinct(chi, radios.directional), 1.0)
    others = ~np.eye(n_radios, dtype=bool)
    kept = np.isfinite(cut.pair_rss) & others
    lost = (full.graph.matrix == 1) & (cut.graph.matrix == 0)
    gained = (full.graph.matrix == 0) & (cut.graph.matrix == 1)
    i, j = np.nonzero(np.triu(others & ~kept, 1))
    directional = radios.directional
    bound = above_threshold_bound(np.linalg.norm(radios.positions[i] - radios.positions[j], axis=1),
                                  directional[i], directional[j], rf, antenna).sum()
    reach = cutoff_distances(rf, antenna, cutoff_sigmas)
    return {
        "radios": n_radios, "cutoff_sigmas": cutoff_sigmas,
        "cutoff_distance_m": {"omni_omni": float(reach[0, 0]), "quad_omni": float(reach[1, 0]),
                              "quad_quad": float(reach[1, 1])},
        "pairs_kept_fraction": float(kept.sum() / others.sum()),
        "max_rss_difference_on_kept_db": float(np.abs(cut.rss_per_antenna[kept]
                                                      - full.rss_per_antenna[kept]).max()),
        "max_full_rss_of_cut_pair_dbw": float(full.pair_rss[others & ~kept].max()),
        "threshold_dbw": rf.rss_threshold_db,
        "links_full": int(full.graph.matrix.sum()) // 2, "links_cutoff": int(cut.graph.matrix.sum()) // 2,
        "links_lost": int(lost.sum()) // 2, "links_gained": int(gained.sum()) // 2,
        "index_full": full.graph.index, "index_cutoff": cut.graph.index,
        "components_full": full.graph.n_components, "components_cutoff": cut.graph.n_components,
        "expected_links_lost_bound": float(bound),
    }


def run_bench(counts: list[int], steps: int = 30, baseline_max: int = 50,
              cutoff_counts: list[int] = (200, 1000), full_max: int = 200) -> dict:
    """Per radio count: service, model and naive-baseline ms per step; the cutoff section.

    See the module docstring. The full model runs only up to ``full_max`` radios.
    """
    report: dict = {"counts": {}, "baseline": "naive per-pair Python loop of the same RF model"}
    for n in counts:
        if n > full_max:
            continue
        service_s, nbytes = service_step_seconds(n, steps if n <= 100 else max(5, steps // 3))
        model_s = measure(n, steps if n <= 100 else max(5, steps // 3))
        row = {"ms_per_step": service_s * 1e3, "model_ms_per_step": model_s * 1e3,
               "bytes_published_per_step": nbytes, "baseline_ms_per_step": None, "speedup": None}
        if n <= baseline_max:
            base_s = naive_seconds(n, 3 if n <= 20 else 1)
            row["baseline_ms_per_step"] = base_s * 1e3
            row["speedup"] = base_s / service_s
        report["counts"][str(n)] = row
    cutoff: dict = {"layout": f"field of {FIELD_DENSITY_PER_M2:g} radios/m^2, altitude 0-20 m",
                    "cutoff_sigmas": CUTOFF_SIGMAS, "counts": {}}
    for n in cutoff_counts:
        few = steps if n <= 100 else max(5, steps // 3)
        row = {"model_ms_per_step": measure(n, few, layout=field_layout,
                                            cutoff_sigmas=CUTOFF_SIGMAS) * 1e3,
               "full_model_ms_per_step": None}
        if n <= full_max:
            row["full_model_ms_per_step"] = measure(n, few, layout=field_layout) * 1e3
        service_s, nbytes = service_step_seconds(n, few, layout=field_layout,
                                                 cutoff_sigmas=CUTOFF_SIGMAS)
        row["service_ms_per_step"], row["bytes_published_per_step"] = service_s * 1e3, nbytes
        cutoff["counts"][str(n)] = row
    if cutoff_counts:
        cutoff["effect"] = cutoff_effect(min(max(cutoff_counts), full_max))
    report["cutoff"] = cutoff
    return report


if __name__ == "__main__":
    import json

    print(json.dumps(run_bench([10, 50, 200]), indent=2))
