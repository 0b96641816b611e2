"""Figures of a lift run like Figs. 2.7-2.11 and 2.14-2.17 (matplotlib, Agg backend).

Which dissertation figure each one corresponds to, per experiment, is in docs/figures.md;
the dashed and dotted vertical lines are the Setup -> Pull and Pull -> Raise switches of
the mode-switching tension (2.47), each with its legend entry.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import numpy as np  # noqa: E402

from bridge.figure_files import DEFAULT_PLOT_FORMAT, save_figure  # noqa: E402
from mission.lift.metrics import LiftSeries, first_time  # noqa: E402
from mission.lift.modes import LiftMode  # noqa: E402


TIME_LABEL = "sim time t (s)"  # every time axis: sim time, as lift.csv's t_s
# the mode switches' vertical lines: (mode entered, legend text, line style)
MODE_LINES = ((LiftMode.PULL, "Setup -> Pull", "--"), (LiftMode.RAISE, "Pull -> Raise", ":"))


def _mode_lines(ax, s: LiftSeries, labelled: bool) -> None:
    """The mode switches as vertical lines; ``labelled``: with their legend entries."""
    for mode, text, style in MODE_LINES:
        t = first_time(s, mode)
        if t is not None:
            ax.axvline(t, color="k", linestyle=style, linewidth=0.9,
                       label=f"{text} ({t:.2f} s)" if labelled else None)


def _legend_below(fig, ax) -> None:
    """``ax``'s legend under the panels, in one row: no run's curves can sit under it."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=9)


def write_plots(s: LiftSeries, out_dir: Path, stem: str, r_l0: np.ndarray, height: float,
                true_mass_kg: float | None = None, plot_format: str = DEFAULT_PLOT_FORMAT) -> list[Path]:
    """Write ``<stem>_z`` (Fig. 2.14/2.16), ``<stem>_errors`` (Fig. 2.15/2.17) and, when the
    mission ran an estimator, ``<stem>_mass`` (Fig. 2.10(b)) as ``plot_format`` files;
    return their paths."""
    out_dir = Path(out_dir)
    paths = []
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True, layout="constrained")
    axes[0].plot(s.t, s.r_ref[:, 2], "r", label="reference")
    axes[0].plot(s.t, s.r_q[:, 2], "b", label="quadrotor")
    axes[0].set_ylabel("z_q (m)")
    axes[1].plot(s.t, s.v_ref[:, 2], "r")
    axes[1].plot(s.t, s.v_q[:, 2], "b")
    axes[1].set_ylabel("dz_q/dt (m/s)")
    axes[1].set_xlabel(TIME_LABEL)
    for k, ax in enumerate(axes):
        _mode_lines(ax, s, labelled=k == 0)
        ax.grid(True, alpha=0.3)
    _legend_below(fig, axes[0])
    fig.suptitle(f"{stem}: quadrotor height and vertical speed")
    paths.append(save_figure(fig, out_dir / f"{stem}_z", plot_format, dpi=100))

    r_lf = np.asarray(r_l0, float) + np.array([0.0, 0.0, height])
    errors = ((s.r_ref - s.r_q, "e_rq (m)"), (s.v_ref - s.v_q, "e_vq (m/s)"), (r_lf - s.r_l, "e_rl (m)"))
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True, layout="constrained")
    for k, (ax, (e, label)) in enumerate(zip(axes, errors)):
        for i, (name, color) in enumerate(zip("xyz", "rgb")):
            ax.plot(s.t, e[:, i], color, label=name)
        ax.set_ylabel(label)
        _mode_lines(ax, s, labelled=k == 0)
        ax.grid(True, alpha=0.3)
    _legend_below(fig, axes[0])
    axes[-1].set_xlabel(TIME_LABEL)
    fig.suptitle(f"{stem}: quadrotor tracking errors and load position error")
    paths.append(save_figure(fig, out_dir / f"{stem}_errors", plot_format, dpi=100))

    if not np.isfinite(s.mass).any():
        return paths  # no estimate (e.g. Fig. 2.11): no mass figure
    fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
    ax.plot(s.t, s.mass, "b", label="estimated")
    if true_mass_kg is not None:
        t_raise = first_time(s, LiftMode.RAISE)
        quad = s.mass[0] if s.mass.size else 0.0
        truth = np.where(s.t >= (t_raise if t_raise is not None else np.inf), true_mass_kg, quad)
        ax.plot(s.t, truth, "r--", label="true")
    _mode_lines(ax, s, labelled=True)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("system mass (kg)")
    _legend_below(fig, ax)
    ax.grid(True, alpha=0.3)
    fig.suptitle(f"{stem}: BGF estimate of the system mass")
    paths.append(save_figure(fig, out_dir / f"{stem}_mass", plot_format, dpi=100))
    return paths
