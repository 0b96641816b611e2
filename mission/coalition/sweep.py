"""The experiments of Sec. 5.4: Fig. 5.4 (epsilon) and Fig. 5.5 (diameter of [gamma, Gamma]).

Each point runs ``trials`` random instances (:mod:`mission.coalition.generate`), solves each
with Algorithm 5.2 and with the MILP optimum, and records c, w, H of both. Trial k of point p
draws from ``default_rng(SeedSequence([seed, p, k]))``: the same seed gives the same bytes,
and a shorter sweep repeats the first points of a longer one.

An infeasible trial (no coalition, (5.14) fails) has no coalition weight: w of Sec. 5.4 on
the empty coalition would be sum_j (0 - w^tau_j) / w^tau_j = -M (-5 in Sec. 5.4), not 0.
So w is averaged over the feasible trials only (``w_mean_feasible``), and the trials CSV
leaves an infeasible trial's w empty. c and H of the empty coalition are 0 by their own
formulas (|C| = 0; (5.21) with n = 0), which is how the text counts them ("c_mean is zero",
"H_mean ... is zero for the cases that a coalition cannot be found"): ``c_mean`` and
``H_mean`` average every trial that way, ``c_mean_feasible`` and ``H_mean_feasible`` the
feasible ones. ``feasible_fraction`` is the share of trials with a coalition, the figure
the text's "no coalition exists when epsilon > 0.8" is about. ``w_fleet`` is the weight of
the whole fleet C = A, the coalition Proposition 5.2 gives without any planning: the
do-nothing baseline beside Algorithm 5.2 and the optimum (its c is N).

The figure draws the means over the feasible trials, the feasible fraction in a panel of
its own (the text's claim shaded), and marks the points where no trial had a coalition.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridge.figure_files import DEFAULT_PLOT_FORMAT, save_figure
from bridge.progress import CountProgress
from mission.coalition.generate import random_instance
from mission.coalition.model import InfeasibleTask, surplus
from mission.coalition.solution import heuristic, optimum

NODE_LIMIT = 100_000  # branch-and-bound nodes per MILP stage; N = 20 needs a few
TRIAL_FIELDS = ("value", "trial", "feasible", "c", "w", "H", "c_opt", "w_opt", "H_opt", "opt_proven", "w_fleet",
                "redrawn")
MEAN_FIELDS = ("value", "trials", "feasible", "feasible_fraction", "c_mean", "c_mean_feasible", "w_mean_feasible",
               "H_mean", "H_mean_feasible", "c_opt_mean", "c_opt_mean_feasible", "w_opt_mean_feasible",
               "H_opt_mean", "H_opt_mean_feasible", "w_fleet_mean_feasible", "gap_mean", "gap_max")
TEXT_NO_COALITION_ABOVE = 0.8  # Sec. 5.4: "no coalition exists when epsilon > 0.8" (c_mean = 0)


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
        # the empty coalition: c = 0 and H = 0 by their formulas; w undefined (it would be -M)
        return {**row, "feasible": 0, "c": 0, "w": None, "H": 0.0, "c_opt": 0, "w_opt": None, "H_opt": 0.0,
                "opt_proven": 1, "w_fleet": None}
    o, proven = optimum(inst.problem, time_limit_s=None, node_limit=NODE_LIMIT)  # no wall clock: same bytes
    return {**row, "feasible": 1, "c": h.cardinality, "w": h.surplus, "H": h.heterogeneity,
            "c_opt": o.cardinality, "w_opt": o.surplus, "H_opt": o.heterogeneity, "opt_proven": int(proven),
            "w_fleet": surplus(inst.problem, range(inst.problem.n_agents))}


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
    """Per point: the trial count, the feasible count and fraction, c and H over every trial
    (the empty coalition's 0) and over the feasible ones, w (and the whole fleet's w) over
    the feasible ones only (NaN where none was feasible), and Algorithm 5.2's gap to the
    optimum over the feasible ones."""
    out = []
    for value in dict.fromkeys(r["value"] for r in rows):
        group = [r for r in rows if r["value"] == value]
        feasible = [r for r in group if r["feasible"]]
        entry = {"value": value, "trials": len(group), "feasible": len(feasible),
                 "feasible_fraction": len(feasible) / len(group)}
        for method in ("", "_opt"):
            c, w, H = f"c{method}", f"w{method}", f"H{method}"
            entry[f"{c}_mean"] = float(np.mean([r[c] for r in group]))
            entry[f"{H}_mean"] = float(np.mean([r[H] for r in group]))
            for key in (c, w, H):
                entry[f"{key}_mean_feasible"] = float(np.mean([r[key] for r in feasible])) if feasible else np.nan
        entry["w_fleet_mean_feasible"] = float(np.mean([r["w_fleet"] for r in feasible])) if feasible else np.nan
        gaps = np.array([r["c"] - r["c_opt"] for r in feasible], dtype=float)
        entry["gap_mean"] = float(gaps.mean()) if gaps.size else 0.0
        entry["gap_max"] = int(gaps.max()) if gaps.size else 0
        out.append(entry)
    return out


def _fmt(value) -> str:
    """A CSV cell: floats to 10 digits; an undefined value (None, NaN) as an empty cell."""
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return ""
    return f"{value:.10g}" if isinstance(value, float) else str(value)


def write_csv(path: Path, fields: tuple[str, ...], rows: list[dict]) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(fields)
        for row in rows:
            writer.writerow([_fmt(row[f]) for f in fields])


# the figure's y axes: metric -> label ((5.21) for H; w as defined in Sec. 5.4)
METRIC_LABELS = {"c": "coalition size c = |C|", "w": "coalition weight w", "H": "heterogeneity H (5.21)"}


def plot(stem: Path, experiment: Experiment, table: list[dict], seed: int,
         plot_format: str = DEFAULT_PLOT_FORMAT) -> Path:
    """Fig. 5.4 / 5.5: mean c, w, H over the feasible trials against the swept value,
    heuristic and optimum, points without a feasible trial marked infeasible; below them
    the fraction of trials with a coalition, with the text's "no coalition for
    epsilon > 0.8" shaded on the epsilon sweep."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([r["value"] for r in table])
    infeasible = x[[r["feasible"] == 0 for r in table]]
    label = "epsilon (probability of a zero entry)" if experiment.name == "epsilon" else "diameter |Gamma - gamma|"
    fig, axes = plt.subplots(4, 1, figsize=(6.4, 9.6), sharex=True, layout="constrained")
    for ax, key in zip(axes, ("c", "w", "H")):
        ax.plot(x, [r[f"{key}_mean_feasible"] for r in table], "o-", color="tab:blue", label="Algorithm 5.2")
        ax.plot(x, [r[f"{key}_opt_mean_feasible"] for r in table], "s--", color="tab:orange", ms=4,
                label="optimum (min |C|, MILP)")
        if infeasible.size:
            ax.plot(infeasible, np.zeros(infeasible.size), "x", color="tab:red", ms=9, mew=2,
                    transform=ax.get_xaxis_transform(), clip_on=False,
                    label="infeasible: no trial had a coalition (5.14)")
        ax.set_ylabel(f"mean {METRIC_LABELS[key]}")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    share = axes[3]
    share.plot(x, [r["feasible_fraction"] for r in table], "o-", color="tab:green", label="trials with a coalition")
    if experiment.name == "epsilon" and x.max() > TEXT_NO_COALITION_ABOVE:
        share.axvspan(TEXT_NO_COALITION_ABOVE, x.max(), color="tab:red", alpha=0.12,
                      label=f"text: no coalition for epsilon > {TEXT_NO_COALITION_ABOVE:g}")
        share.legend(loc="best", fontsize=8)
    share.set_ylim(-0.05, 1.05)
    share.set_ylabel("feasible fraction")
    share.grid(True, alpha=0.3)
    share.set_xlabel(label)
    fixed = (f"N = {experiment.n_agents}, M = {experiment.n_resources}, gamma = {experiment.gamma}, "
             + (f"Gamma = {experiment.big_gamma}" if experiment.name == "epsilon" else f"epsilon = {experiment.epsilon:g}"))
    fig.suptitle(f"Coalitions over {experiment.name}: {fixed}\n{experiment.trials} trials per point "
                 f"(c, w, H: means over the feasible ones), seed {seed}", fontsize=9)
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
