"""The coalition planner's figure: who was chosen for the task, and what each brings.

``<name>_coalition`` (in the run's plot format): (a) the bipartite graph of resources and
agents (Fig. 5.3(a)), an edge wherever agent a_i has resource r_j (W^A (5.8)), its width
the share of the requirement w^tau_j (5.6) the agent covers; the coalition C (Fig. 5.3(d))
in colour with each member's join order, the agents left out in grey; (b) per resource,
the members' amounts stacked against the requirement w^tau (5.13).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bridge.figure_files import DEFAULT_PLOT_FORMAT, save_figure  # noqa: E402
from mission.coalition.solution import Solution  # noqa: E402

CHOSEN, LEFT_OUT = "tab:blue", "0.7"


def write_coalition_figure(solution: Solution, task: str, out_dir: Path, name: str,
                           plot_format: str = DEFAULT_PLOT_FORMAT, relative: bool = False) -> Path:
    """Write ``<name>_coalition`` (module docstring) and return its path. ``relative``: panel
    (b) in shares of w^tau (resources in different units, the planner's roles)."""
    problem = solution.problem
    # resources by name: the multi-process bus hands the planner its tables with sorted
    # keys, the in-process bus in the scenario's order; the figure is the same on both
    order = sorted(range(len(problem.resources)), key=lambda j: problem.resources[j])
    W, w_tau = problem.capabilities[:, order], problem.requirement[order]
    resources = [problem.resources[j] for j in order]
    members = list(solution.members)
    n_agents, n_resources = W.shape
    fig, axes = plt.subplots(1, 2, figsize=(12, max(4.8, 0.42 * n_agents + 1.2)), layout="constrained",
                             width_ratios=(1.15, 1))

    ax = axes[0]
    y_agent = np.linspace(1.0, 0.0, n_agents)
    y_resource = np.linspace(0.8, 0.2, n_resources) if n_resources > 1 else np.array([0.5])
    for i in range(n_agents):
        for j in range(n_resources):
            if W[i, j] > 0:
                chosen = i in members
                ax.plot([0.0, 1.0], [y_resource[j], y_agent[i]], color=CHOSEN if chosen else LEFT_OUT,
                        lw=0.6 + 5.0 * W[i, j] / w_tau[j], alpha=0.9 if chosen else 0.6, zorder=1)
    for j, resource in enumerate(resources):
        ax.plot(0.0, y_resource[j], "s", ms=14, color="tab:green", zorder=2)
        ax.annotate(f"{resource}\nw^tau = {w_tau[j]:g}", (0.0, y_resource[j]), xytext=(-14, 0),
                    textcoords="offset points", ha="right", va="center", fontsize=9)
    for i, agent in enumerate(problem.agents):
        chosen = i in members
        ax.plot(1.0, y_agent[i], "o", ms=11, color=CHOSEN if chosen else "w", mec="k" if chosen else LEFT_OUT,
                zorder=2)
        order = f"{members.index(i) + 1}. " if chosen else ""
        ax.annotate(f"{order}{agent}", (1.0, y_agent[i]), xytext=(12, 0), textcoords="offset points",
                    ha="left", va="center", fontsize=9, color="k" if chosen else "0.45")
    ax.plot([], [], "-", color=CHOSEN, lw=3, label="member of C: its resources")
    ax.plot([], [], "-", color=LEFT_OUT, lw=3, label="left out")
    ax.set(xlim=(-0.55, 1.5), ylim=(-0.08, 1.08), title="(a) resources and agents; edge width: share of w^tau")
    ax.axis("off")
    ax.legend(loc="lower center", fontsize=9, ncol=2, bbox_to_anchor=(0.5, -0.06))

    ax = axes[1]
    x = np.arange(n_resources)
    bottom = np.zeros(n_resources)
    colours = plt.get_cmap("tab20")(np.linspace(0.0, 1.0, max(len(members), 1), endpoint=False))
    scale = w_tau if relative else np.ones(n_resources)
    for k, i in enumerate(members):
        ax.bar(x, W[i] / scale, 0.55, bottom=bottom, color=colours[k], edgecolor="k", lw=0.5,
               label=f"{k + 1}. {problem.agents[i]}")
        bottom += W[i] / scale
    ax.hlines(w_tau / scale, x - 0.38, x + 0.38, color="r", lw=2.5, label="requirement w^tau (5.6)")
    ax.set_xticks(x, resources)
    ax.set(ylabel="share of w^tau" if relative else "amount", title=f"(b) the coalition's resources: |C| = {len(members)}, "
           f"w = {solution.surplus:.3g}, H = {solution.heterogeneity:.3g}")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"{name}: the coalition for the task {task!r}")
    return save_figure(fig, Path(out_dir) / f"{name}_coalition", plot_format)
