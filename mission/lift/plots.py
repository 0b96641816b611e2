"""PNG figures of a lift run like Figs. 2.7-2.11 and 2.14-2.17 (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import numpy as np  # noqa: E402

from mission.lift.metrics import LiftSeries, first_time  # noqa: E402
from mission.lift.modes import LiftMode  # noqa: E402


TIME_LABEL = "sim time t (s)"  # every time axis: sim time, as lift.csv's t_s


def _mode_lines(ax, s: LiftSeries) -> None:
    for mode in (LiftMode.PULL, LiftMode.RAISE):
        t = first_time(s, mode)
        if t is not None:
            ax.axvline(t, color="k", linestyle="--", linewidth=0.8)


# The dissertation's figures of each experiment: (z and z-dot, errors).
FIGURES = {
    "exp2": ("2.16(a)-(b)", "2.17(a)"), "exp3": ("2.16(c)-(d)", "2.17(b)"),
    "sim2d": ("2.7(b)", "2.8(a)"), "sim3d": ("2.9(b)", "2.10(a)"), "unknown_mass": ("2.9(b)", "2.10(a)"),
    "no_estimator": ("2.11(a)", "2.11(b)"),
}
DEFAULT_FIGURES = ("2.14", "2.15")


def write_plots(s: LiftSeries, out_dir: Path, stem: str, r_l0: np.ndarray, height: float,
                true_mass_kg: float | None = None, experiment: str = "exp1") -> list[Path]:
    """Write ``<stem>_z.png`` (Fig. 2.14/2.16), ``<stem>_errors.png`` (Fig. 2.15/2.17) and,
    when the mission ran an estimator, ``<stem>_mass.png`` (Fig. 2.10(b)); return their
    paths. ``experiment`` picks the figure numbers named in the titles."""
    fig_z, fig_err = FIGURES.get(experiment, DEFAULT_FIGURES)
    out_dir = Path(out_dir)
    paths = []
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True, layout="constrained")
    axes[0].plot(s.t, s.r_ref[:, 2], "r", label="reference")
    axes[0].plot(s.t, s.r_q[:, 2], "b", label="quadrotor")
    axes[0].set_ylabel("z_q (m)")
    axes[0].legend(loc="lower right")
    axes[1].plot(s.t, s.v_ref[:, 2], "r")
    axes[1].plot(s.t, s.v_q[:, 2], "b")
    axes[1].set_ylabel("dz_q/dt (m/s)")
    axes[1].set_xlabel(TIME_LABEL)
    for ax in axes:
        _mode_lines(ax, s)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{stem}: z position and velocity (cf. Fig. {fig_z})")
    paths.append(out_dir / f"{stem}_z.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)

    r_lf = np.asarray(r_l0, float) + np.array([0.0, 0.0, height])
    errors = ((s.r_ref - s.r_q, "e_rq (m)"), (s.v_ref - s.v_q, "e_vq (m/s)"), (r_lf - s.r_l, "e_rl (m)"))
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True, layout="constrained")
    for ax, (e, label) in zip(axes, errors):
        for i, (name, color) in enumerate(zip("xyz", "rgb")):
            ax.plot(s.t, e[:, i], color, label=name)
        ax.set_ylabel(label)
        _mode_lines(ax, s)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel(TIME_LABEL)
    fig.suptitle(f"{stem}: tracking and load errors (cf. Fig. {fig_err})")
    paths.append(out_dir / f"{stem}_errors.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)

    if not np.isfinite(s.mass).any():
        return paths  # no estimate (e.g. Fig. 2.11): no mass figure
    fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
    ax.plot(s.t, s.mass, "b", label="estimated")
    if true_mass_kg is not None:
        t_raise = first_time(s, LiftMode.RAISE)
        quad = s.mass[0] if s.mass.size else 0.0
        truth = np.where(s.t >= (t_raise if t_raise is not None else np.inf), true_mass_kg, quad)
        ax.plot(s.t, truth, "r--", label="true")
    _mode_lines(ax, s)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("system mass (kg)")
    ax.legend(loc="lower right")
    ax.grid(True, alpha=0.3)
    fig.suptitle(f"{stem}: BGF mass estimate (cf. Fig. 2.10(b))")
    paths.append(out_dir / f"{stem}_mass.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    return paths
