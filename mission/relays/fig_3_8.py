"""Fig. 3.8 from ``skyground trials`` sweeps, and the paired comparison of the arms.

    python -m mission.relays.fig_3_8 sweeps/relays-independent sweeps/relays-cooperative \
        [--hold sweeps/relays-hold] --out fig_3_8.png [--json comparison.json] [--paired]

(``--out`` ending in .pdf or .svg writes that format.)

Reads each sweep's ``timeseries/team.csv`` (mean and std over the seeds of the relative
connectivity index c at every row of the team monitor) and ``aggregate.json`` (each seed's
time-average c, fraction of time with 3 or 4 sensors connected, Q-table messages, how far
any relay reference and relay went outside the workspace), plots mean +- std of c every
0.5 s per arm (Fig. 3.8 (a) and (b), and the hold baseline) and prints the figures.
``--paired`` adds, per pair of arms, the per-seed differences of :data:`PAIRED_METRICS`
over the seeds every arm completed: mean, 95 % t interval, paired t and p (scipy.stats).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np

METRICS = {
    "c_mean": "participants.team.c_mean",
    "c_min": "participants.team.c_min",
    "connected_fraction": "participants.team.connected_fraction",
    "fraction_3_or_4_connected": "participants.team.fraction_3_or_4_connected",
    "min_relay_relay_distance_m": "participants.team.min_relay_relay_distance_m",
    "min_sensor_sensor_clearance_m": "participants.monitor.min_sensor_sensor_clearance_m",
    "min_sensor_obstacle_clearance_m": "participants.monitor.min_sensor_obstacle_clearance_m",
}
RELAYS = ("r1_learn", "r2_learn", "r3_learn")
PAIRED_METRICS = ("c_mean", "connected_fraction")
PAIRS = (("cooperative", "independent"), ("independent", "hold"), ("cooperative", "hold"))


def per_seed(sweep: Path, key: str) -> dict[int, float]:
    """Seed -> value of the aggregate metric ``key`` (seeds without it left out)."""
    agg = json.loads((sweep / "aggregate.json").read_text())
    m = agg["metrics"].get(key)
    if m is None:
        return {}
    return {seed: float(v) for seed, v in zip(agg["seeds"], m["values"]) if v is not None}


def paired_difference(a: dict[int, float], b: dict[int, float], confidence: float = 0.95) -> dict:
    """a - b per seed over the seeds both have: mean, the t interval, paired t and p, wins."""
    from scipy import stats

    seeds = sorted(set(a) & set(b))
    d = np.array([a[s] - b[s] for s in seeds])
    out = {"seeds": len(seeds), "mean": float(d.mean()) if d.size else None,
           "a_higher": int(np.sum(d > 0)), "b_higher": int(np.sum(d < 0)), "equal": int(np.sum(d == 0))}
    if d.size > 1:
        sem = float(stats.sem(d))
        low, high = (stats.t.interval(confidence, d.size - 1, loc=d.mean(), scale=sem) if sem > 0
                     else (float(d.mean()), float(d.mean())))
        test = stats.ttest_rel([a[s] for s in seeds], [b[s] for s in seeds]) if sem > 0 else None
        out.update({"std": float(d.std(ddof=1)), f"ci{round(confidence * 100)}": [float(low), float(high)],
                    "t": None if test is None else float(test.statistic),
                    "p": None if test is None else float(test.pvalue)})
    return out


def paired_comparison(sweeps: dict[str, Path]) -> dict:
    """:func:`paired_difference` of every :data:`PAIRS` pair present, per :data:`PAIRED_METRICS` metric."""
    out = {}
    for metric in PAIRED_METRICS:
        values = {arm: per_seed(path, METRICS[metric]) for arm, path in sweeps.items()}
        out[metric] = {f"{a}-{b}": paired_difference(values[a], values[b])
                       for a, b in PAIRS if a in values and b in values}
    return out


def _outside(x: np.ndarray, y: np.ndarray, workspace: tuple[float, ...]) -> np.ndarray:
    """x-y distance of each point outside the workspace box, m (0 inside)."""
    x0, x1, y0, y1 = workspace[:4]
    return np.hypot(np.maximum.reduce([x0 - x, np.zeros_like(x), x - x1]),
                    np.maximum.reduce([y0 - y, np.zeros_like(y), y - y1]))


def _column(path: Path, *names: str) -> list[np.ndarray]:
    with path.open() as stream:
        rows = list(csv.DictReader(stream))
    return [np.array([float(r[n]) for r in rows]) for n in names]


def recorded_excursions(sweep: Path, world: str = "fig_3_5", start_s: float = 8.0,
                        seeds: list[int] | None = None) -> dict:
    """From each trial's own CSVs: how far the recorded q_ref and the relays went outside W.

    ``q_ref``: every learning call's reference (``r<j>_learn.csv``); ``relays_after_start``:
    the relays' flown x-y positions (``relays-<k>.csv``) from ``start_s`` (the end of the
    deployment) on. Per sweep (``seeds``: only those; default every completed trial's
    folder): the largest distance outside, m, and the trials with any.
    """
    from mission.relays.obstacles import load_world

    workspace = load_world(world).workspace
    worst_ref, worst_relay, refs_out, relays_out = 0.0, 0.0, 0, 0
    trials = sorted(sweep.glob("seed-*/summary.json"))
    if seeds is not None:
        trials = [t for t in trials if int(t.parent.name.removeprefix("seed-")) in set(seeds)]
    for summary in trials:
        folder = summary.parent
        ref = max((float(_outside(*_column(f, "q_ref_x_m", "q_ref_y_m"), workspace).max(initial=0.0))
                   for f in folder.glob("r*_learn.csv")), default=0.0)
        relay = 0.0
        for f in folder.glob("relays-*.csv"):
            t, x, y = _column(f, "t_s", "x_m", "y_m")
            relay = max(relay, float(_outside(x[t >= start_s], y[t >= start_s], workspace).max(initial=0.0)))
        worst_ref, worst_relay = max(worst_ref, ref), max(worst_relay, relay)
        refs_out += ref > 0.0
        relays_out += relay > 0.0
    return {"trials": len(trials), "q_ref_max_outside_m": worst_ref, "trials_q_ref_outside": refs_out,
            "relays_after_start_max_outside_m": worst_relay, "trials_relay_outside_after_start": relays_out}


def workspace_excursions(sweep: Path) -> dict:
    """Largest x-y distance outside the workspace over the seeds and relays: of q_ref and of the relays.

    From the summaries (the relay's excursion counted from the start of the deployment)
    and, where the trials' folders are there, from their CSVs (:func:`recorded_excursions`).
    """
    out = {}
    for name in ("max_q_ref_outside_workspace_m", "max_outside_workspace_m"):
        worst = [max(per_seed(sweep, f"participants.{r}.{name}").values(), default=0.0) for r in RELAYS]
        out[name] = max(worst)
    out["trials_relay_outside"] = len({seed for r in RELAYS for seed, v in
                                       per_seed(sweep, f"participants.{r}.max_outside_workspace_m").items() if v > 0})
    if any(sweep.glob("seed-*/summary.json")):
        out["recorded"] = recorded_excursions(sweep, seeds=json.loads((sweep / "aggregate.json").read_text())["seeds"])
    return out


def read_series(sweep: Path, every_s: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t_s, mean c, std c) of a sweep every ``every_s``, from ``timeseries/team.csv``."""
    with (sweep / "timeseries" / "team.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    t = np.array([float(r["t_s"]) for r in rows])
    mean = np.array([float(r["c_mean"]) for r in rows])
    std = np.array([float(r["c_std"]) if r["c_std"] not in ("", "nan") else 0.0 for r in rows])
    keep = np.isclose(np.mod(t + 1e-9, every_s), 0.0, atol=1e-6)
    return t[keep], mean[keep], std[keep]


def summarize_sweep(sweep: Path) -> dict:
    """Distribution over the seeds of each metric of :data:`METRICS` and the Q-table totals."""
    agg = json.loads((sweep / "aggregate.json").read_text())
    metrics = agg["metrics"]
    out: dict = {"seeds": len(agg["seeds"]), "failed": [f["seed"] for f in agg.get("failed", [])]}
    for name, key in METRICS.items():
        m = metrics.get(key)
        if m is None:
            continue
        values = [v for v in m["values"] if v is not None]
        out[name] = {"mean": m["mean"], "std": m["std"] if m["std"] != "" else None,
                     "min": m["min"], "max": m["max"], "values": values}
    totals = {}
    for field in ("sent", "received", "lost", "expected"):
        per_seed = np.zeros(len(agg["seeds"]))
        for relay in RELAYS:
            m = metrics.get(f"participants.{relay}.q_exchange.{field}")
            if m is not None:
                per_seed += np.array([v or 0 for v in m["values"]], float)
        totals[field] = {"mean": float(per_seed.mean()), "total": int(per_seed.sum())}
    out["q_exchange"] = totals
    out["workspace"] = workspace_excursions(sweep)
    return out


def plot(series: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]], out: Path) -> Path:
    """Mean +- std of c per arm, one panel each, into ``out`` (.png, .pdf or .svg)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bridge.figure_files import save_figure_to

    fig, axes = plt.subplots(len(series), 1, figsize=(7, 3 * len(series)), sharex=True, squeeze=False)
    axes = axes[:, 0]
    for ax, (label, (t, mean, std)) in zip(axes, series.items()):
        ax.fill_between(t, mean - std, np.minimum(mean + std, 1.0), alpha=0.25, lw=0, label="mean +- std")
        ax.errorbar(t, mean, yerr=std, fmt="x", capsize=2, lw=0.8, label="mean and std over the seeds")
        ax.axhline(1.0, color="k", ls=":", lw=0.8, label="c = 1: every sensor connected")
        ax.legend(loc="lower right", fontsize=8)
        ax.set_ylim(0.0, 1.1)
        ax.set_ylabel("connectivity index c (3.24)")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("sim time t (s)")
    fig.tight_layout()
    return save_figure_to(fig, out, dpi=120)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("independent", type=Path, help="sweep folder of relays-independent")
    parser.add_argument("cooperative", type=Path, help="sweep folder of relays-cooperative")
    parser.add_argument("--hold", type=Path, default=None,
                        help="sweep folder of the hold baseline (relays-independent with r*_learn.learn=false)")
    parser.add_argument("--out", type=Path, default=Path("fig_3_8.png"))
    parser.add_argument("--json", type=Path, default=None, help="also write the comparison here")
    parser.add_argument("--paired", action="store_true",
                        help="paired differences of the arms per seed with 95 %% t intervals")
    args = parser.parse_args(argv)
    sweeps = {"independent": args.independent, "cooperative": args.cooperative}
    series = {"(a) independent learning, w = 1": read_series(args.independent),
              "(b) cooperative learning, w = 0.5": read_series(args.cooperative)}
    if args.hold is not None:
        sweeps["hold"] = args.hold
        series["(c) hold baseline: the deployment's references kept, no learning"] = read_series(args.hold)
    plot(series, args.out)
    comparison = {arm: summarize_sweep(path) for arm, path in sweeps.items()}
    comparison["figure"] = str(args.out)
    if args.paired:
        comparison["paired"] = paired_comparison(sweeps)
    text = json.dumps(comparison, indent=1, default=lambda x: None if isinstance(x, float) and math.isnan(x) else x)
    if args.json:
        args.json.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
