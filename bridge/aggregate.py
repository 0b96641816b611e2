"""The aggregate of a multi-trial sweep: per-metric statistics and per-bin time series.

Reads the run folders ``seed-<S>`` of a sweep and writes, into one folder:

- ``aggregate.json``: every metric's n, mean, std, min, max and each seed's value, the
  seeds that completed and the ones that failed (with their error);
- ``aggregate.csv``: the same metrics, one row each, one column per seed;
- ``timeseries/<file>.csv``: for each CSV present in every completed run, each column's
  mean and std per time bin (the rows' ``t_s``, the same on every seed's lockstep grid);
- ``distributions.png``: the distributions of a handful of metrics.

Everything depends only on the run folders' contents, in sorted seed order, and floats are
written with ``repr``: the aggregate of shards merged is byte-identical to the aggregate of
the same sweep run in one go. std is the sample standard deviation (ddof = 1), empty with
fewer than two values.
"""

from __future__ import annotations

import csv
import fnmatch
import json
import math
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bridge.figure_files import DEFAULT_PLOT_FORMAT, save_figure
from bridge.timeseries import TimeSeriesWriter

PLOTTED_BY_DEFAULT = 6


@dataclass
class Trials:
    """The runs of a sweep, read from their folders."""

    sweep: dict
    summaries: dict[int, dict] = field(default_factory=dict)  # completed seed -> summary.json
    folders: dict[int, Path] = field(default_factory=dict)  # completed seed -> run folder
    failed: dict[int, str] = field(default_factory=dict)  # seed -> error line


def run_error(folder: Path) -> str | None:
    """None if the run in ``folder`` completed, else what went wrong (one line)."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        summary = None
    if summary is not None and summary.get("completed") and not summary.get("stopped_by_user"):
        return None
    if summary is not None and summary.get("error"):
        return str(summary["error"]).splitlines()[0]
    try:
        lines = [ln for ln in (folder / "trial.log").read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        lines = []
    if lines:
        return lines[-1].strip()
    if summary is not None and summary.get("stopped_by_user"):
        return "stopped before the end"
    return "no summary.json: the run did not finish"


def read_trials(folders: dict[int, Path], sweep: dict) -> Trials:
    """Read the run ``folders`` (seed -> folder; a missing folder counts as failed)."""
    trials = Trials(sweep=sweep)
    for seed in sorted(folders):
        folder = folders[seed]
        error = run_error(folder) if folder.is_dir() else "no run folder (its shard did not run?)"
        if error is None:
            trials.summaries[seed] = json.loads((folder / "summary.json").read_text())
            trials.folders[seed] = folder
        else:
            trials.failed[seed] = error
    return trials


def _skipped(path: str, skip: Sequence[str]) -> bool:
    return any(path == s or path.startswith((s + ".", s + "[")) for s in skip)


def flatten(value, prefix: str, skip: Sequence[str] = ()) -> dict[str, float | int]:
    """Numeric leaves of ``value`` under dotted keys (``a.b[0]``); booleans as 0/1."""
    out: dict[str, float | int] = {}
    if _skipped(prefix, skip):
        return out
    if isinstance(value, bool):
        out[prefix] = int(value)
    elif isinstance(value, (int, float)) and math.isfinite(value):
        out[prefix] = value
    elif isinstance(value, dict):
        for key, item in value.items():
            out.update(flatten(item, f"{prefix}.{key}", skip))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            out.update(flatten(item, f"{prefix}[{i}]", skip))
    return out


def metrics_of(summary: dict) -> dict[str, float | int]:
    """The participants' numeric summary metrics, without the nondeterministic keys."""
    return flatten(summary.get("participants", {}), "participants", summary.get("nondeterministic_keys", ()))


def metric_table(trials: Trials) -> dict[str, dict]:
    """Metric key -> n, mean, std, min, max and values (aligned with the sorted seeds)."""
    per_seed = {seed: metrics_of(s) for seed, s in sorted(trials.summaries.items())}
    keys = sorted(set().union(*per_seed.values())) if per_seed else []
    table = {}
    for key in keys:
        values = [per_seed[seed].get(key) for seed in per_seed]
        present = [float(v) for v in values if v is not None]
        table[key] = {  # statistics: exact sums, so equal values give std 0.0, not 1e-15
            "n": len(present),
            "mean": statistics.fmean(present),
            "std": statistics.stdev(present) if len(present) > 1 else None,
            "min": min(v for v in values if v is not None),
            "max": max(v for v in values if v is not None),
            "values": values,
        }
    return table


def _read_csv(path: Path) -> tuple[list[str], np.ndarray] | None:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or "t_s" not in rows[0]:
        return None
    header, body = rows[0], [r for r in rows[1:] if len(r) == len(rows[0])]
    keep = []
    for j, name in enumerate(header):
        try:
            np.array([r[j] for r in body], dtype=float)
            keep.append(j)
        except ValueError:
            continue  # a text column: no mean
    data = np.array([[float(r[j]) for j in keep] for r in body], dtype=float).reshape(len(body), len(keep))
    return [header[j] for j in keep], data


def timeseries_table(folders: Iterable[Path], name: str) -> tuple[list[str], list[list]] | None:
    """Header and rows of the per-bin mean/std of ``name`` over the runs in ``folders``."""
    tables = [_read_csv(folder / name) for folder in folders]
    if not tables or any(t is None for t in tables) or len({tuple(t[0]) for t in tables}) != 1:
        return None
    columns = tables[0][0]
    ti = columns.index("t_s")
    data = [t[1] for t in tables]
    bins = np.unique(np.concatenate([d[:, ti] for d in data]))
    count = np.zeros(bins.size)
    total = np.zeros((bins.size, len(columns)))
    index = [np.searchsorted(bins, d[:, ti]) for d in data]
    for d, idx in zip(data, index):
        np.add.at(count, idx, 1.0)
        np.add.at(total, idx, d)
    # columns may hold -inf (no link, dB): inf - inf is NaN there, and the bins where every
    # seed agrees get their value back below
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / count[:, None]
        dev = np.zeros_like(total)
        for d, idx in zip(data, index):
            np.add.at(dev, idx, (d - mean[idx]) ** 2)
        std = np.sqrt(dev / (count[:, None] - 1.0))
    low, high = np.full_like(total, np.inf), np.full_like(total, -np.inf)
    for d, idx in zip(data, index):
        np.minimum.at(low, idx, d)
        np.maximum.at(high, idx, d)
    same = low == high  # a bin where every seed agrees: its value and 0, without rounding
    mean[same], std[same] = low[same], 0.0
    others = [j for j in range(len(columns)) if j != ti]
    header = ["t_s", "n"] + [f"{columns[j]}_{what}" for j in others for what in ("mean", "std")]
    rows = []
    for b in range(bins.size):
        row: list = [float(bins[b]), int(count[b])]
        for j in others:
            row += [float(mean[b, j]), float(std[b, j]) if count[b] > 1 else ""]
        rows.append(row)
    return header, rows


def common_csv_names(folders: Sequence[Path]) -> list[str]:
    if not folders:
        return []
    names = set.intersection(*({p.name for p in f.glob("*.csv")} for f in folders))
    return sorted(names)


def chosen_metrics(table: dict[str, dict], patterns: Sequence[str]) -> list[str]:
    """The metrics to plot: those matching ``patterns``, else the first that vary."""
    if patterns:
        return [k for k in table if any(fnmatch.fnmatchcase(k, p) for p in patterns)]
    varying = [k for k, row in table.items() if row["min"] != row["max"]]
    return (varying or list(table))[:PLOTTED_BY_DEFAULT]


def plot_distributions(table: dict[str, dict], keys: Sequence[str], stem: Path,
                       plot_format: str = DEFAULT_PLOT_FORMAT) -> None:
    """One strip-and-box panel per metric: every seed's value, the box over them, saved
    as ``stem.<plot_format>``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not keys:
        return
    cols = min(3, len(keys))
    rows = math.ceil(len(keys) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, key in zip(axes.flat, keys):
        values = [v for v in table[key]["values"] if v is not None]
        ax.boxplot(values, widths=0.5, showfliers=False)
        jitter = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else [0.0]
        ax.plot(1 + np.asarray(jitter), values, "o", alpha=0.6, markersize=4)
        row = table[key]
        spread = "" if row["std"] is None else f", std {row['std']:.3g}"
        ax.set_title(f"{key}\nn {row['n']}, mean {row['mean']:.4g}{spread}", fontsize=8)
        ax.set_xticks([])
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(keys):]:
        ax.set_visible(False)
    fig.tight_layout()
    save_figure(fig, stem, plot_format, dpi=90)


def _cell(value) -> str:
    if value is None:
        return ""
    return repr(float(value)) if isinstance(value, float) else str(value)


def write_aggregate(trials: Trials, out_dir: Path, plot_patterns: Sequence[str] = (),
                    plot_format: str = DEFAULT_PLOT_FORMAT) -> dict:
    """Write the aggregate files of ``trials`` into ``out_dir`` (the distributions figure
    as ``plot_format``); return aggregate.json's content."""
    out_dir.mkdir(parents=True, exist_ok=True)
    seeds = sorted(trials.summaries)
    table = metric_table(trials)
    folders = [trials.folders[s] for s in seeds]
    series = {}
    for name in common_csv_names(folders):
        result = timeseries_table(folders, name)
        if result is None:
            continue
        header, rows = result
        (out_dir / "timeseries").mkdir(exist_ok=True)
        with TimeSeriesWriter(out_dir / "timeseries" / name, header) as writer:
            for row in rows:
                writer.write(row)
        series[name] = {"file": f"timeseries/{name}", "bins": len(rows), "columns": header}
    names = sorted({s.get("scenario") for s in trials.summaries.values()} - {None})
    aggregate = {
        "scenario": names[0] if len(names) == 1 else names,
        "sweep": trials.sweep,
        "seeds": seeds,
        "failed": [{"seed": s, "error": e} for s, e in sorted(trials.failed.items())],
        "metrics": table,
        "timeseries": series,
    }
    (out_dir / "aggregate.json").write_text(json.dumps(aggregate, indent=2, sort_keys=True, allow_nan=False) + "\n")
    with open(out_dir / "aggregate.csv", "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(["metric", "n", "mean", "std", "min", "max"] + [f"seed_{s}" for s in seeds])
        for key, row in table.items():
            writer.writerow([key] + [_cell(row[k]) for k in ("n", "mean", "std", "min", "max")]
                            + [_cell(v) for v in row["values"]])
    plot_distributions(table, chosen_metrics(table, plot_patterns), out_dir / "distributions", plot_format)
    return aggregate
