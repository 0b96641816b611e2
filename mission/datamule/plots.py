"""Figures like Figs. 4.7-4.10 of the tracking mission, from its CSV outputs (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from channel.cone import ConnectivityCone  # noqa: E402


def _read(path: Path) -> np.ndarray:
    return np.genfromtxt(path, delimiter=",", names=True)


def _mark(ax, t_s: float | None) -> None:
    if t_s is not None:
        ax.axvline(t_s, color="k", ls="--", lw=0.8)


def write_tracking_plots(out_dir: Path, name: str, cone: ConnectivityCone, t_s: float | None,
                         min_bit_rate_bps: float, phi_max_deg: float) -> list[Path]:
    """``<name>_fig4_7.png`` ... ``<name>_fig4_10.png`` from ``<name>.csv`` and ``<name>_optical.csv``."""
    d = _read(out_dir / f"{name}.csv")
    o = _read(out_dir / f"{name}_optical.csv")
    paths = []

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    ax = axes[0]
    ax.plot(d["rx_x_m"], d["rx_y_m"], "k:", label="Rx")
    ax.plot(d["tx_x_m"], d["tx_y_m"], "b-", lw=1, label="Tx")
    ax.plot(d["rx_x_m"][0], d["rx_y_m"][0], "ks", mfc="none")
    ax.plot(d["rx_x_m"][-1], d["rx_y_m"][-1], "ks")
    ax.plot(d["tx_x_m"][0], d["tx_y_m"][0], "bo", mfc="none")
    ax.plot(d["tx_x_m"][-1], d["tx_y_m"][-1], "bo")
    ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title="(a) xy paths (cf. Fig. 4.7)")
    ax.legend(fontsize=8)
    axes[1].plot(d["t_s"], d["z_r_m"], "g:", lw=0.8, label="z_r")
    axes[1].plot(d["t_s"], d["r_m"], "k--", label="actual")
    axes[1].set(xlabel="t (s)", ylabel="range (m)", title="(b) range (4.15)")
    axes[2].plot(d["t_s"], d["z_b_rad"], "g:", lw=0.8, label="z_b")
    axes[2].plot(d["t_s"], d["b_rad"], "k--", label="actual")
    axes[2].set(xlabel="t (s)", ylabel="bearing (rad)", title="(c) bearing (4.16)")
    for ax in axes[1:]:
        ax.legend(fontsize=8)
    paths.append(_save(fig, out_dir / f"{name}_fig4_7.png"))

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, true, est, label in zip(axes, ("rx_x_m", "rx_y_m", "rx_theta_rad"),
                                    ("est_x_m", "est_y_m", "est_theta_rad"),
                                    ("x_Rx (m)", "y_Rx (m)", "theta (rad)")):
        truth = np.unwrap(d[true]) if "theta" in true else d[true]
        guess = np.unwrap(d[est]) if "theta" in est else d[est]
        ax.plot(d["t_s"], truth, "k--", label="actual")
        ax.plot(d["t_s"], guess, "b-", lw=1, label="particle filter")
        ax.set(xlabel="t (s)", ylabel=label)
        ax.legend(fontsize=8)
    axes[1].set_title("Receiver state and estimate (cf. Fig. 4.8)")
    paths.append(_save(fig, out_dir / f"{name}_fig4_8.png"))

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    axes[0].plot(o["t_s"], o["distance_m"], "b-")
    axes[0].axhline(cone.slant_height_m, color="k", ls="-.")
    axes[0].set(xlabel="t (s)", ylabel="d (m)", title="(a) distance Tx-Rx")
    axes[1].plot(o["t_s"], np.degrees(o["psi_rad"]), "b-", label="psi")
    axes[1].plot(o["t_s"], np.degrees(o["phi_rad"]), "r-", label="phi")
    axes[1].axhline(np.degrees(cone.half_angle_rad), color="b", ls="-.")
    axes[1].axhline(phi_max_deg, color="r", ls="-.")
    axes[1].set(xlabel="t (s)", ylabel="angle (deg)", title="(b) psi and pointing error phi")
    axes[1].legend(fontsize=8)
    axes[2].plot(d["t_s"], np.degrees(d["pan_rad"]), label="pan alpha")
    axes[2].plot(d["t_s"], np.degrees(d["tilt_rad"]), label="tilt beta")
    axes[2].set(xlabel="t (s)", ylabel="deg", title="(c) gimbal (4.28) (cf. Fig. 4.9)")
    axes[2].legend(fontsize=8)
    for ax in axes:
        _mark(ax, t_s)
    paths.append(_save(fig, out_dir / f"{name}_fig4_9.png"))

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    floor = min_bit_rate_bps / 1e6 / 100.0   # two decades under B_min: below it there is no link
    axes[0].semilogy(o["t_s"], np.maximum(o["down_bps"] / 1e6, floor), "b-")
    axes[0].set(xlabel="t (s)", ylabel="Mbit/s", title="(a) downlink bit rate (4.9)")
    axes[1].semilogy(o["t_s"], np.maximum(o["down_bps"] / 1e6, floor), "b-", label="downlink")
    axes[1].semilogy(o["t_s"], np.maximum(o["up_bps"] / 1e6, floor), "r-", label="uplink")
    axes[1].set(xlabel="t (s)", ylabel="Mbit/s", title="(b) downlink and uplink (cf. Fig. 4.10)")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.axhline(min_bit_rate_bps / 1e6, color="k", ls="-.")
        ax.set_ylim(bottom=floor)
        _mark(ax, t_s)
    paths.append(_save(fig, out_dir / f"{name}_fig4_10.png"))
    return paths


def _save(fig, path: Path) -> Path:
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.13, top=0.9, wspace=0.28)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
