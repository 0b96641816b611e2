"""Fig. 3.8 from two ``skyground trials`` sweeps, and the comparison of the learning modes.

    python -m mission.relays.fig_3_8 sweeps/relays-independent sweeps/relays-cooperative \
        --out fig_3_8.png [--json comparison.json]

(``--out`` ending in .pdf or .svg writes that format.)

Reads each sweep's ``timeseries/team.csv`` (mean and std over the seeds of the relative
connectivity index c at every row of the team monitor) and ``aggregate.json`` (each seed's
time-average c, fraction of time with 3 or 4 sensors connected, Q-table messages), plots
mean +- std of c every 0.5 s for both modes (Fig. 3.8 (a) and (b)) and prints the figures.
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
    return out


def plot(series: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]], out: Path) -> Path:
    """Mean +- std of c per learning mode, one panel each, into ``out`` (.png, .pdf or .svg)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bridge.figure_files import save_figure_to

    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for ax, (label, (t, mean, std)) in zip(axes, series.items()):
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
    parser.add_argument("--out", type=Path, default=Path("fig_3_8.png"))
    parser.add_argument("--json", type=Path, default=None, help="also write the comparison here")
    args = parser.parse_args(argv)
    series = {"(a) independent learning, w = 1": read_series(args.independent),
              "(b) cooperative learning, w = 0.5": read_series(args.cooperative)}
    plot(series, args.out)
    comparison = {"independent": summarize_sweep(args.independent),
                  "cooperative": summarize_sweep(args.cooperative), "figure": str(args.out)}
    text = json.dumps(comparison, indent=1, default=lambda x: None if isinstance(x, float) and math.isnan(x) else x)
    if args.json:
        args.json.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
