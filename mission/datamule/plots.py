"""Figures like Figs. 4.7-4.10 of the tracking mission, from its CSV outputs (matplotlib, Agg).

Every threshold line has its legend entry: d_C and the cone's half angle psi_max (4.10),
phi_max, B_min, and t_s, the sim time from which the transmitter stays in the cone.
Which dissertation figure each file corresponds to is in docs/figures.md.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bridge.figure_files import DEFAULT_PLOT_FORMAT, save_figure  # noqa: E402
from channel.cone import ConnectivityCone  # noqa: E402

TIME_LABEL = "sim time t (s)"  # the CSVs' t_s
LEGEND = 9  # legend font size (pt)


def _read(path: Path) -> np.ndarray:
    return np.genfromtxt(path, delimiter=",", names=True)


def _mark(ax, t_s: float | None) -> None:
    if t_s is not None:
        ax.axvline(t_s, color="k", ls="--", lw=0.8, label=f"t_s = {t_s:.2f} s (in the cone from here)")


def _row(width: float = 15.0, panels: int = 3):
    return plt.subplots(1, panels, figsize=(width, 4.6), layout="constrained")


def write_tracking_plots(out_dir: Path, name: str, cone: ConnectivityCone, t_s: float | None,
                         min_bit_rate_bps: float, phi_max_deg: float,
                         plot_format: str = DEFAULT_PLOT_FORMAT) -> list[Path]:
    """``<name>_fig4_7`` ... ``<name>_fig4_10`` (``plot_format`` files) from ``<name>.csv``
    and ``<name>_optical.csv``."""
    d = _read(out_dir / f"{name}.csv")
    o = _read(out_dir / f"{name}_optical.csv")
    paths = []

    fig, axes = plt.subplots(1, 3, figsize=(15, 5), layout="constrained", width_ratios=(1.2, 1, 1))
    ax = axes[0]
    ax.plot(d["rx_x_m"], d["rx_y_m"], "k:", lw=1.5, label="Rx (receiver)")
    ax.plot(d["tx_x_m"], d["tx_y_m"], "b-", lw=1, label="Tx (quadrotor)")
    ax.plot(d["rx_x_m"][0], d["rx_y_m"][0], "ks", mfc="none", label="Rx start")
    ax.plot(d["rx_x_m"][-1], d["rx_y_m"][-1], "ks", label="Rx end")
    ax.plot(d["tx_x_m"][0], d["tx_y_m"][0], "bo", mfc="none", label="Tx start")
    ax.plot(d["tx_x_m"][-1], d["tx_y_m"][-1], "bo", label="Tx end")
    ax.set_aspect("equal", adjustable="datalim")  # equal scales, the panel's full size
    ax.set(xlabel="x (m)", ylabel="y (m)", title="(a) x-y paths")
    ax.legend(fontsize=LEGEND, loc="best")
    axes[1].plot(d["t_s"], d["z_r_m"], "g:", lw=0.8, label="measured (z_r, z_b)")
    axes[1].plot(d["t_s"], d["r_m"], "k--", label="actual")
    axes[1].set(xlabel=TIME_LABEL, ylabel="range z_r (m)", title="(b) range (4.15)")
    axes[2].plot(d["t_s"], d["z_b_rad"], "g:", lw=0.8)
    axes[2].plot(d["t_s"], d["b_rad"], "k--")
    axes[2].set(xlabel=TIME_LABEL, ylabel="bearing z_b (rad)", title="(c) bearing (4.16)")
    # one legend for (b) and (c), under them: the measurements' noise fills both panels
    fig.legend(*axes[1].get_legend_handles_labels(), loc="outside lower right", ncol=2, fontsize=LEGEND)
    fig.suptitle(f"{name}: paths and the receiver's range and bearing measurements")
    paths.append(save_figure(fig, out_dir / f"{name}_fig4_7", plot_format))

    fig, axes = _row()
    for ax, true, est, label in zip(axes, ("rx_x_m", "rx_y_m", "rx_theta_rad"),
                                    ("est_x_m", "est_y_m", "est_theta_rad"),
                                    ("x_Rx (m)", "y_Rx (m)", "theta_Rx (rad)")):
        truth = np.unwrap(d[true]) if "theta" in true else d[true]
        guess = np.unwrap(d[est]) if "theta" in est else d[est]
        ax.plot(d["t_s"], truth, "k--", label="actual")
        ax.plot(d["t_s"], guess, "b-", lw=1, label="particle filter")
        ax.set(xlabel=TIME_LABEL, ylabel=label)
        ax.legend(fontsize=LEGEND)
    fig.suptitle(f"{name}: receiver state and its particle-filter estimate (Alg. 4.1-4.2)")
    paths.append(save_figure(fig, out_dir / f"{name}_fig4_8", plot_format))

    fig, axes = _row()
    axes[0].plot(o["t_s"], o["distance_m"], "b-", label="d")
    axes[0].axhline(cone.slant_height_m, color="k", ls="-.", label=f"d_C = {cone.slant_height_m:.2f} m (4.10)")
    axes[0].set(xlabel=TIME_LABEL, ylabel="d (m)", title="(a) distance Tx-Rx")
    axes[1].plot(o["t_s"], np.degrees(o["psi_rad"]), "b-", label="psi")
    axes[1].plot(o["t_s"], np.degrees(o["phi_rad"]), "r-", label="phi")
    half = np.degrees(cone.half_angle_rad)
    axes[1].axhline(half, color="b", ls="-.", label=f"cone half angle {half:.1f} deg")
    axes[1].axhline(phi_max_deg, color="r", ls="-.", label=f"phi_max = {phi_max_deg:g} deg")
    axes[1].set(xlabel=TIME_LABEL, ylabel="angle (deg)", title="(b) angle psi and pointing error phi")
    top = max(float(np.nanmax(np.degrees(o["psi_rad"]))), half, phi_max_deg)
    axes[1].set_ylim(top=1.55 * top)  # headroom: the five legend entries above the curves
    axes[2].plot(d["t_s"], np.degrees(d["pan_rad"]), label="pan alpha")
    axes[2].plot(d["t_s"], np.degrees(d["tilt_rad"]), label="tilt beta")
    axes[2].set(xlabel=TIME_LABEL, ylabel="angle (deg)", title="(c) gimbal angles (4.28)")
    for ax in axes:
        _mark(ax, t_s)
    axes[0].legend(fontsize=LEGEND)
    axes[1].legend(fontsize=LEGEND - 1, loc="upper right", ncol=2)
    axes[2].legend(fontsize=LEGEND)
    fig.suptitle(f"{name}: distance, angles and gimbal")
    paths.append(save_figure(fig, out_dir / f"{name}_fig4_9", plot_format))

    fig, axes = _row(11.0, 2)
    floor = min_bit_rate_bps / 1e6 / 100.0   # two decades under B_min: below it there is no link
    axes[0].semilogy(o["t_s"], np.maximum(o["down_bps"] / 1e6, floor), "b-", label="downlink")
    axes[0].set(xlabel=TIME_LABEL, ylabel="bit rate (Mbit/s)", title="(a) downlink bit rate (4.9)")
    axes[1].semilogy(o["t_s"], np.maximum(o["down_bps"] / 1e6, floor), "b-", label="downlink")
    axes[1].semilogy(o["t_s"], np.maximum(o["up_bps"] / 1e6, floor), "r-", label="uplink")
    axes[1].set(xlabel=TIME_LABEL, ylabel="bit rate (Mbit/s)", title="(b) downlink and uplink")
    for ax in axes:
        ax.axhline(min_bit_rate_bps / 1e6, color="k", ls="-.", label=f"B_min = {min_bit_rate_bps / 1e6:g} Mbit/s")
        ax.set_ylim(bottom=floor)
        _mark(ax, t_s)
    # one legend for both panels, under them: where the rates run depends on the run
    fig.legend(*axes[1].get_legend_handles_labels(), loc="outside lower center", ncol=4, fontsize=LEGEND)
    fig.suptitle(f"{name}: optical bit rates (no link: drawn at B_min / 100)")
    paths.append(save_figure(fig, out_dir / f"{name}_fig4_10", plot_format))
    return paths
