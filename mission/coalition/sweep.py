"""The experiments of Sec. 5.4: Fig. 5.4 (epsilon) and Fig. 5.5 (diameter of [gamma, Gamma]).

Each point runs ``trials`` random instances (:mod:`mission.coalition.generate`), solves each
with Algorithm 5.2 and with the MILP optimum, and records c, w, H of both. Means are over
every trial, infeasible ones counting 0 as in the text ("H_mean ... is zero for the cases
that a coalition cannot be found"). Trial k of point p draws from
``default_rng(SeedSequence([seed, p, k]))``: the same seed gives the same bytes, and a
shorter sweep repeats the first points of a longer one.

The figure draws the means over the feasible trials (an infeasible trial's 0 would read as
an empty coalition) and marks the points where no trial had a coalition (5.14) as
infeasible, a gap in the curves; the CSVs keep the text's means over every trial.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridge.figure_files import DEFAULT_PLOT_FORMAT, save_figure
from bridge.progress import CountProgress
from mission.coalition.generate import random_instance
from mission.coalition.model import InfeasibleTask
from mission.coalition.solution import heuristic, optimum

NODE_LIMIT = 100_000  # branch-and-bound nodes per MILP stage; N = 20 needs a few
TRIAL_FIELDS = ("value", "trial", "feasible", "c", "w", "H", "c_opt", "w_opt", "H_opt", "opt_proven", "redrawn")
MEAN_FIELDS = ("value", "trials", "feasible", "c_mean", "w_mean", "H_mean", "c_opt_mean", "w_opt_mean",
               "H_opt_mean", "gap_mean", "gap_max")


@dataclass(frozen=True)
class Experiment:
    """One figure's sweep: which parameter moves and the fixed ones (Sec. 5.4)."""

    name: str  # "epsilon" or "diameter"
    values: tuple[float, ...]
    trials: int = 10
    n_agents: int = 20
    n_resources: int = 5
    epsilon: float = 0.5
    gamma: int = 5
    big_gamma: int = 50

    def instance_args(self, value: float) -> dict:
        if self.name == "epsilon":
            return dict(epsilon=float(value), gamma=self.gamma, big_gamma=self.big_gamma)
        return dict(epsilon=self.epsilon, gamma=self.gamma, big_gamma=self.gamma + int(round(value)))


def frange(start: float, stop: float, step: float) -> tuple[float, ...]:
    """start, start + step, ..., stop (inclusive), rounded to 10 digits."""
    count = int(round((stop - start) / step)) + 1
    return tuple(round(start + k * step, 10) for k in range(count))


def run_trial(experiment: Experiment, point: int, trial: int, seed: int) -> dict:
    value = experiment.values[point]
    rng = np.random.default_rng(np.random.SeedSequence([seed, point, trial]))
    inst = random_instance(rng, experiment.n_agents, experiment.n_resources, **experiment.instance_args(value))
    row = {"value": value, "trial": trial, "redrawn": inst.redrawn}
    try:
        h = heuristic(inst.problem)
    except InfeasibleTask:
        return {**row, "feasible": 0, "c": 0, "w": 0.0, "H": 0.0, "c_opt": 0, "w_opt": 0.0, "H_opt": 0.0,
                "opt_proven": 1}
    o, proven = optimum(inst.problem, time_limit_s=None, node_limit=NODE_LIMIT)  # no wall clock: same bytes
    return {**row, "feasible": 1, "c": h.cardinality, "w": h.surplus, "H": h.heterogeneity,
            "c_opt": o.cardinality, "w_opt": o.surplus, "H_opt": o.heterogeneity, "opt_proven": int(proven)}


def run(experiment: Experiment, seed: int, progress: bool = False) -> list[dict]:
    """Every trial of every point, in order."""
    bar = CountProgress(len(experiment.values) * experiment.trials, progress, f"sweep-{experiment.name}")
    rows = []
    try:
        for p in range(len(experiment.values)):
            for k in range(experiment.trials):
                rows.append(run_trial(experiment, p, k, seed))
                bar.tick()
    finally:
        bar.close()
    return rows


def feasibility(values, draws: int, seed: int, **instance) -> list[tuple[float, float]]:
    """(epsilon, fraction of ``draws`` random instances where (5.14) holds) for each epsilon."""
    out = []
    for p, epsilon in enumerate(values):
        rng = np.random.default_rng(np.random.SeedSequence([seed, p]))
        ok = sum(not random_instance(rng, epsilon=float(epsilon), **instance).problem.uncovered() for _ in range(draws))
        out.append((float(epsilon), ok / draws))
    return out


def means(rows: list[dict]) -> list[dict]:
    out = []
    for value in dict.fromkeys(r["value"] for r in rows):
        group = [r for r in rows if r["value"] == value]
        col = {f: np.array([r[f] for r in group], dtype=float) for f in TRIAL_FIELDS}
        feasible = col["feasible"] > 0
        gaps = (col["c"] - col["c_opt"])[feasible]
        out.append({"value": value, "trials": len(group), "feasible": int(feasible.sum()),
                    **{f"{f}_mean": float(col[f].mean()) for f in ("c", "w", "H", "c_opt", "w_opt", "H_opt")},
                    "gap_mean": float(gaps.mean()) if gaps.size else 0.0,
                    "gap_max": int(gaps.max()) if gaps.size else 0})
    return out


def _fmt(value) -> str:
    return f"{value:.10g}" if isinstance(value, float) else str(value)


def write_csv(path: Path, fields: tuple[str, ...], rows: list[dict]) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(fields)
        for row in rows:
            writer.writerow([_fmt(row[f]) for f in fields])


# the figure's y axes: metric -> label ((5.21) for H; w as defined in Sec. 5.4)
METRIC_LABELS = {"c": "coalition size c = |C|", "w": "coalition weight w", "H": "heterogeneity H (5.21)"}


def feasible_means(table: list[dict], key: str) -> np.ndarray:
    """The mean of ``key`` (e.g. ``c``, ``w_opt``) over the feasible trials of each point;
    NaN where none was feasible. The table's means count infeasible trials as 0."""
    return np.array([r[f"{key}_mean"] * r["trials"] / r["feasible"] if r["feasible"] else np.nan for r in table])


def plot(stem: Path, experiment: Experiment, table: list[dict], seed: int,
         plot_format: str = DEFAULT_PLOT_FORMAT) -> Path:
    """Fig. 5.4 / 5.5: mean c, w, H over the feasible trials against the swept value,
    heuristic and optimum; points without a feasible trial marked infeasible."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([r["value"] for r in table])
    infeasible = x[[r["feasible"] == 0 for r in table]]
    label = "epsilon (probability of a zero entry)" if experiment.name == "epsilon" else "diameter |Gamma - gamma|"
    fig, axes = plt.subplots(3, 1, figsize=(6.4, 7.6), sharex=True, layout="constrained")
    for ax, key in zip(axes, ("c", "w", "H")):
        ax.plot(x, feasible_means(table, key), "o-", color="tab:blue", label="Algorithm 5.2")
        ax.plot(x, feasible_means(table, f"{key}_opt"), "s--", color="tab:orange", ms=4,
                label="optimum (min |C|, MILP)")
        if infeasible.size:
            ax.plot(infeasible, np.zeros(infeasible.size), "x", color="tab:red", ms=9, mew=2,
                    transform=ax.get_xaxis_transform(), clip_on=False,
                    label="infeasible: no trial had a coalition (5.14)")
        ax.set_ylabel(f"mean {METRIC_LABELS[key]}")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel(label)
    fixed = (f"N = {experiment.n_agents}, M = {experiment.n_resources}, gamma = {experiment.gamma}, "
             + (f"Gamma = {experiment.big_gamma}" if experiment.name == "epsilon" else f"epsilon = {experiment.epsilon:g}"))
    fig.suptitle(f"Coalitions over {experiment.name}: {fixed}\n{experiment.trials} trials per point "
                 f"(means over the feasible ones), seed {seed}", fontsize=9)
    return save_figure(fig, stem, plot_format)


def write_outputs(out_dir: Path, experiment: Experiment, rows: list[dict], seed: int,
                  plot_format: str = DEFAULT_PLOT_FORMAT) -> dict[str, Path]:
    """``sweep_<name>_trials.csv``, ``sweep_<name>.csv`` (means) and the figure
    ``sweep_<name>.<plot_format>``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = f"sweep_{experiment.name}"
    table = means(rows)
    paths = {"trials": out_dir / f"{stem}_trials.csv", "means": out_dir / f"{stem}.csv"}
    write_csv(paths["trials"], TRIAL_FIELDS, rows)
    write_csv(paths["means"], MEAN_FIELDS, table)
    paths["plot"] = plot(out_dir / stem, experiment, table, seed, plot_format)
    return paths
