"""Contour maps like Figs. 4.2 and 4.14, written to PNG.

``python -m channel.plots --out DIR`` writes ``fig_4_2_optical_bitrate.png`` and
``fig_4_14_signal_strength.png``. Grids are pure functions; drawing uses matplotlib's
object API with the Agg canvas (no pyplot, no global backend switch).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bridge.figure_files import DEFAULT_PLOT_FORMAT, add_plot_format_argument, save_figure
from channel.cone import connectivity_cone
from channel.optical import bit_rate, received_power, signal_strength_db
from channel.params import OpticalParams, RfParams, load_optical, load_rf
from channel.rf import rss_db

log = logging.getLogger(__name__)


def optical_bitrate_grid(params: OpticalParams, phi_rad: float, x: np.ndarray,
                         y_or_z: np.ndarray, plane: str, height_m: float = 0.0) -> np.ndarray:
    """log10 of the bit rate (4.9) for a transmitter around an up-looking receiver at 0.

    ``plane="xz"``: transmitter at (x, 0, z); ``plane="xy"``: at (x, y, height_m).
    The pointing error is held at ``phi_rad`` as in Fig. 4.2; ``nan`` where no light.
    """
    gx, gy = np.meshgrid(x, y_or_z)
    horiz, vert = (np.abs(gx), gy) if plane == "xz" else (np.hypot(gx, gy), np.full_like(gx, height_m))
    d = np.hypot(horiz, vert)
    psi = np.arctan2(horiz, vert)
    rate = bit_rate(received_power(np.maximum(d, 1e-6), phi_rad, psi, params), params)
    with np.errstate(divide="ignore"):
        return np.where(rate > 0, np.log10(np.maximum(rate, 1e-300)), np.nan)


def rf_strength_grid(params: RfParams, x: np.ndarray, y_or_z: np.ndarray, plane: str,
                     height_m: float = 5.0) -> np.ndarray:
    """Noise-free RSS (4.35), dBW, of a receiver around an omni transmitter at 0, Fig. 4.14(a)."""
    gx, gy = np.meshgrid(x, y_or_z)
    d = np.hypot(gx, gy) if plane == "xz" else np.sqrt(gx * gx + gy * gy + height_m ** 2)
    return rss_db(d, params)


def optical_strength_grid(params: OpticalParams, x: np.ndarray, y_or_z: np.ndarray, plane: str,
                          height_m: float = 5.0) -> np.ndarray:
    """Noise-free P_OW (4.37), dBW, fixed up/down transceivers (phi = psi), Fig. 4.14(b)."""
    gx, gy = np.meshgrid(x, y_or_z)
    horiz, vert = (np.abs(gx), gy) if plane == "xz" else (np.hypot(gx, gy), np.full_like(gx, height_m))
    d = np.maximum(np.hypot(horiz, vert), 1e-6)
    angle = np.where(vert > 0, np.arctan2(horiz, vert), np.pi)
    strength = signal_strength_db(received_power(d, angle, angle, params))
    return np.where(np.isfinite(strength), strength, np.nan)  # white where g(psi) = 0


def _contour(ax, x, y, z, title, label, levels=12):
    cs = ax.contourf(x, y, z, levels=levels, cmap="viridis")
    ax.contour(x, y, z, levels=cs.levels, colors="k", linewidths=0.3)
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal")
    ax.figure.colorbar(cs, ax=ax, label=label, shrink=0.8)


def figure_4_2(params: OpticalParams, out: Path, bitrate_bps: float = 10e6,
               plot_format: str = DEFAULT_PLOT_FORMAT) -> Path:
    """Fig. 4.2: log10 bit rate for phi = 0, 25, 50 deg (x-z plane and x-y at h)."""
    fig = Figure(figsize=(13, 8), layout="constrained")  # colorbar labels clear of the next panel
    FigureCanvasAgg(fig)
    x = np.linspace(-5, 5, 201)
    z = np.linspace(0.01, 5, 200)
    for col, phi_deg in enumerate((0.0, 25.0, 50.0)):
        phi = np.deg2rad(phi_deg)
        cone = connectivity_cone(params, bitrate_bps, phi)
        ax = fig.add_subplot(2, 3, col + 1)
        grid = np.minimum(optical_bitrate_grid(params, phi, x, z, "xz"), 9.99)
        _contour(ax, x, z, grid, f"phi = {phi_deg:.0f} deg, d = {cone.slant_height_m:.2f} m",
                 "log10 B (7 = 10 Mbit/s)", levels=np.arange(5.0, 10.5, 0.5))
        ax.set_xlabel("x (m)")
        if col == 0:
            ax.set_ylabel("z (m)")
        ax = fig.add_subplot(2, 3, col + 4)
        _contour(ax, x, x, optical_bitrate_grid(params, phi, x, x, "xy", cone.height_m),
                 f"x-y plane at h = {cone.height_m:.2f} m", "log10 B")
        ax.set_xlabel("x (m)")
        if col == 0:
            ax.set_ylabel("y (m)")
    return save_figure(fig, out / "fig_4_2_optical_bitrate", plot_format)


def figure_4_14(rf: RfParams, optical: OpticalParams, out: Path, plot_format: str = DEFAULT_PLOT_FORMAT) -> Path:
    """Fig. 4.14: RF (a) and optical (b) signal strength, azimuth (z = 5 m) and elevation planes."""
    fig = Figure(figsize=(11, 9))
    fig.subplots_adjust(wspace=0.45)  # the colorbar labels clear of the next panel's axis label
    FigureCanvasAgg(fig)
    x = np.linspace(-10, 10, 201)
    z = np.linspace(0.05, 10, 200)
    grids = [(rf_strength_grid(rf, x, x, "xy"), "(a) RF, x-y plane (z = 5 m)", x),
             (rf_strength_grid(rf, x, z, "xz"), "(a) RF, x-z plane", z),
             (optical_strength_grid(optical, x, x, "xy"), "(b) OW, x-y plane (z = 5 m)", x),
             (optical_strength_grid(optical, x, z, "xz"), "(b) OW, x-z plane", z)]
    for k, (grid, title, second) in enumerate(grids):
        ax = fig.add_subplot(2, 2, k + 1)
        _contour(ax, x, second, grid, title, "signal strength (dBW)")
        ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)" if "x-y" in title else "z (m)")
    return save_figure(fig, out / "fig_4_14_signal_strength", plot_format)


def main(argv: list[str] | None = None) -> int:
    """``python -m channel.plots --out DIR [--plot-format F]``: write the contour maps."""
    parser = argparse.ArgumentParser(prog="python -m channel.plots")
    parser.add_argument("--out", type=Path, default=Path("."), help="output directory")
    add_plot_format_argument(parser)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for path in (figure_4_2(load_optical("optical_table_4_1"), args.out, plot_format=args.plot_format),
                 figure_4_14(load_rf("rf_table_4_3"), load_optical("optical_table_4_3"), args.out,
                             args.plot_format)):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
