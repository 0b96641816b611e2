"""Figures like Figs. 4.15-4.17 from the data mule's time series (matplotlib, Agg).

``write_figures(run_dir, name, sensor)`` reads ``<name>.csv`` of one run and writes
``<name>_fig_4_15`` (direction estimates over the RF contours; path over the optical
contours, 3-D and top view) and ``<name>_fig_4_16`` (RSS of the four antennas; optical
strength and its average O with tau_OW), in the run's plot format (PNG by default,
:mod:`bridge.figure_files`). ``python -m mission.datamule.mule_plots SWEEP_DIR`` writes
``fig_4_17`` of a ``skyground trials`` folder: the proximity indices (4.48)
over the search time (mean and standard deviation) and the optical strength after
convergence of each trial (mean, min-max bar). The contours are the channel model without
noise, for reference only (as in the text).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from bridge.figure_files import DEFAULT_PLOT_FORMAT, add_plot_format_argument, save_figure  # noqa: E402
from channel.params import load_optical, load_rf  # noqa: E402
from channel.plots import optical_strength_grid, rf_strength_grid  # noqa: E402

TAU_OW_DBM = -25.0


def read_series(path: Path) -> dict[str, np.ndarray]:
    """The mule's CSV as columns (float arrays)."""
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {name: np.atleast_1d(data[name]) for name in data.dtype.names}


def write_figures(run_dir: Path, name: str, sensor: np.ndarray | None,
                  plot_format: str = DEFAULT_PLOT_FORMAT) -> list[Path]:
    """Figs. 4.15 and 4.16 of one run (module docstring); nothing before the search starts."""
    run_dir = Path(run_dir)
    s = read_series(run_dir / f"{name}.csv")
    search = np.isfinite(s["t_search_s"]) & (s["phase"] == 3)
    if sensor is None or search.sum() < 2:
        return []
    sensor = np.asarray(sensor, float)
    t = s["t_search_s"][search]
    x, y, z = s["x_m"][search], s["y_m"][search], s["z_m"][search]
    return [_fig_4_15(run_dir / f"{name}_fig_4_15", plot_format, s, search, sensor, x, y, z),
            _fig_4_16(run_dir / f"{name}_fig_4_16", plot_format, s, search, t)]


def _fig_4_15(stem: Path, plot_format: str, s, search, sensor, x, y, z) -> Path:
    rf, optical = load_rf("rf_table_4_3"), load_optical("optical_table_4_3")
    span = max(4.0, 1.1 * float(np.max(np.hypot(x - sensor[0], y - sensor[1]))))
    g = np.linspace(-span, span, 161)
    fig = plt.figure(figsize=(17, 5.6), layout="constrained")
    ax = fig.add_subplot(1, 3, 1)
    rf_grid = rf_strength_grid(rf, g, g, "xy", height_m=float(z[0])) + 30.0
    cs = ax.contour(g + sensor[0], g + sensor[1], rf_grid, levels=10, cmap="viridis", linewidths=0.6)
    ax.clabel(cs, fontsize=6, fmt="%.0f")
    updates = np.flatnonzero(search & (np.abs(np.diff(s["mu_x_m"], prepend=0.0)) + np.abs(np.diff(s["mu_y_m"], prepend=0.0)) > 0))
    ax.quiver(s["x_m"][updates], s["y_m"][updates], s["mu_x_m"][updates], s["mu_y_m"][updates], color="tab:red",
              angles="xy", scale_units="xy", scale=0.17 / 0.8, width=0.004, label="mu (4.46), every T")
    ax.plot(x, y, "k-", lw=0.8)
    ax.plot(*sensor[:2], "b^", ms=9, label="sensor")
    ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal",
           title=f"(a) direction estimates\nRF contours (dBm) at z = {z[0]:.1f} m")
    ax.legend(fontsize=9, loc="upper right")
    ax = fig.add_subplot(1, 3, 2, projection="3d")
    ax.plot(x, y, z, "k-", lw=0.8)
    ax.scatter([x[0]], [y[0]], [z[0]], color="tab:green", label="start")
    ax.scatter([x[-1]], [y[-1]], [z[-1]], color="tab:red", label="final")
    ax.scatter([sensor[0]], [sensor[1]], [sensor[2]], color="b", marker="^", s=40, label="sensor")
    ax.set(xlabel="x (m)", ylabel="y (m)", title="(b) path, 3-D view")
    ax.set_zlabel("z (m)", labelpad=2)
    ax.set_box_aspect(None, zoom=0.85)  # room for the z label inside the panel
    ax.legend(fontsize=9, loc="upper left")
    ax = fig.add_subplot(1, 3, 3)
    ow = optical_strength_grid(optical, g, g, "xy", height_m=max(float(z[-1] - sensor[2]), 0.05)) + 30.0
    if np.isfinite(ow).any():
        cs = ax.contour(g + sensor[0], g + sensor[1], ow, levels=8, cmap="magma", linewidths=0.6)
        ax.clabel(cs, fontsize=6, fmt="%.0f")
    ax.plot(x, y, "k-", lw=0.8, label="path")
    ax.plot(x[0], y[0], "o", color="tab:green", label="start")
    ax.plot(x[-1], y[-1], "o", color="tab:red", label="final")
    ax.plot(*sensor[:2], "b^", ms=9, label="sensor")
    ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal",
           title=f"(c) top view\noptical (OW) contours (dBm) at the final height {z[-1]:.2f} m")
    ax.legend(fontsize=9, loc="upper right")
    return save_figure(fig, stem, plot_format)


def _fig_4_16(stem: Path, plot_format: str, s, search, t) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True, layout="constrained")
    for ax, pair in zip(axes[:2], ((1, 3), (2, 4))):
        for i, colour in zip(pair, ("tab:blue", "tab:orange")):
            ax.plot(t, s[f"rss{i}_dbm"][search], lw=0.5, alpha=0.45, color=colour, label=f"antenna {i} RSS")
            ax.plot(t, s[f"q{i}_dbm"][search], lw=1.4, color=colour, label=f"Q_{i} (4.43)")
        ax.set(ylabel="RSS (dBm)")
        ax.legend(fontsize=8, ncol=2)
    axes[0].set_title("(a) received signal strength of the four antennas")
    p_ow = s["p_ow_dbm"][search]
    ax = axes[2]
    ax.plot(t, np.where(np.isfinite(p_ow), p_ow, np.nan), lw=0.6, label="P_OW (4.37)")
    ax.plot(t, np.where(s["o_dbm"][search] > -99.0, s["o_dbm"][search], np.nan), lw=1.2, label="O (4.47)")
    ax.axhline(TAU_OW_DBM, color="r", ls="--", label=f"tau_OW = {TAU_OW_DBM:g} dBm")
    lit = p_ow[np.isfinite(p_ow)]
    ax.set_ylim(min(TAU_OW_DBM - 15.0, float(lit.min()) - 2.0) if lit.size else TAU_OW_DBM - 15.0,
                max(TAU_OW_DBM + 5.0, float(lit.max()) + 2.0) if lit.size else TAU_OW_DBM + 5.0)
    ax.set(xlabel="time from the start of the search (s)", ylabel="optical (dBm)",
           title="(b) optical signal strength")
    ax.legend(fontsize=8)
    return save_figure(fig, stem, plot_format)


def figure_4_17(sweep_dir: Path, name: str = "datamule", bin_s: float = 1.0, shown: int = 50,
                plot_format: str = DEFAULT_PLOT_FORMAT) -> Path:
    """Fig. 4.17 of a sweep folder (module docstring)."""
    sweep_dir = Path(sweep_dir)
    eps, optical = [], []
    for folder in sorted(sweep_dir.glob("seed-*"), key=lambda p: int(p.name[5:])):
        csv, summary = folder / f"{name}.csv", folder / "summary.json"
        if not csv.exists() or not summary.exists():
            continue
        s = read_series(csv)
        ok = np.isfinite(s["t_search_s"]) & np.isfinite(s["eps_xy"])
        eps.append((s["t_search_s"][ok], s["eps_xy"][ok], s["eps_z"][ok]))
        o = json.loads(summary.read_text())["participants"][name]["optical_after_convergence_dbm"]
        optical.append((int(folder.name[5:]), o["mean"], o["min"], o["max"]))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    if eps:
        end = max(float(e[0].max()) for e in eps if e[0].size)
        edges = np.arange(0.0, end + bin_s, bin_s)
        for k, (label, colour) in enumerate((("eps_xy", "tab:blue"), ("eps_z", "tab:orange"))):
            per = np.full((len(eps), len(edges)), np.nan)
            for i, e in enumerate(eps):
                idx = np.searchsorted(e[0], edges)
                valid = idx < e[0].size
                per[i, valid] = e[1 + k][idx[valid]]
            mean, std = np.nanmean(per, axis=0), np.nanstd(per, axis=0)
            axes[0].errorbar(edges[::5], mean[::5], yerr=std[::5], fmt="x", color=colour, capsize=2, label=label)
    axes[0].set(xlabel="time from the start of the search (s)", ylabel="proximity index (4.48)",
                title=f"(a) proximity indices, {len(eps)} trials (mean, std)")
    axes[0].legend()
    shown_rows = [row for row in optical if row[1] is not None][:shown]
    for j, (seed, mean, low, high) in enumerate(shown_rows):
        axes[1].plot([j, j], [low, high], color="0.5", lw=1.0)
        axes[1].plot(j, mean, "kx")
    axes[1].axhline(TAU_OW_DBM, color="r", ls="--", label=f"tau_OW = {TAU_OW_DBM:g} dBm")
    axes[1].xaxis.set_major_locator(MaxNLocator(integer=True))  # trials are counted
    axes[1].set(xlabel="trial (in seed order, those that reached tau_OW)", ylabel="optical strength (dBm)",
                title=f"(b) optical strength after convergence, {len(shown_rows)} trials (mean, min-max)")
    axes[1].legend()
    fig.tight_layout()
    return save_figure(fig, sweep_dir / "fig_4_17", plot_format)


def main(argv: list[str] | None = None) -> int:
    """``python -m mission.datamule.mule_plots SWEEP_DIR``: write ``fig_4_17`` (PNG by default)."""
    parser = argparse.ArgumentParser(prog="python -m mission.datamule.mule_plots")
    parser.add_argument("sweep_dir", type=Path)
    parser.add_argument("--name", default="datamule", help="the mule mission's participant name")
    add_plot_format_argument(parser)
    args = parser.parse_args(argv)
    print(figure_4_17(args.sweep_dir, args.name, plot_format=args.plot_format))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
