"""Figures like Fig. 3.3: the x-y paths among obstacles and target regions, and the
relay-sensor distances over time with delta_r (matplotlib, Agg). The target lines, delta_r
and the mission's start each have a legend entry."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from bridge.figure_files import DEFAULT_PLOT_FORMAT, save_figure  # noqa: E402
from mission.relays.obstacles import World  # noqa: E402
from mission.relays.summary import Record, relay_sensor_distances  # noqa: E402


def write_plots(record: Record, world: World, delta_r: float, d_osens: float, out_dir: Path,
                name: str, marks: dict[str, float] | None = None,
                plot_format: str = DEFAULT_PLOT_FORMAT) -> list[Path]:
    """``<name>_paths`` (Fig. 3.3(b)) and ``<name>_distances`` (Fig. 3.3(c)/(d)), ``plot_format`` files.

    ``marks`` (label -> sim time, s) are drawn as vertical lines on the distances, as
    Fig. 3.3 marks the instants the targets are reached; a dotted line marks the mission's start.
    """
    out_dir = Path(out_dir)
    t = record.t_s
    sensors, relays = record.sensor_positions, record.relay_positions
    paths = []

    fig, ax = plt.subplots(figsize=(6, 6))
    x0, x1, y0, y1, _ = world.workspace
    for o in world.obstacles:
        ax.add_patch(Polygon(o.vertices, closed=True, color="0.45", alpha=0.8))
        ax.annotate(o.name, o.centre, ha="center", va="center", color="w", fontsize=8)
    for target in world.targets:
        ax.add_patch(Circle(target.centre, target.radius_m, color="tab:green", alpha=0.5))
        ax.add_patch(Circle(target.centre, d_osens, fill=False, ls=":", color="tab:green"))
        ax.annotate(target.name, target.centre, ha="center", va="center", fontsize=8)
    ax.plot(*world.base, "ks", ms=8, label="base station")
    for i, s in enumerate(record.sensors):
        ax.plot(sensors[:, i, 0], sensors[:, i, 1], lw=1.2, label=s)
        ax.plot(sensors[-1, i, 0], sensors[-1, i, 1], "o", color=ax.lines[-1].get_color())
    for j, r in enumerate(record.relays):
        ax.plot(relays[:, j, 0], relays[:, j, 1], "k--", lw=1.0, label=f"{r} (aerial)")
        ax.add_patch(Circle(relays[-1, j, :2], delta_r, fill=False, ls="--", color="k", alpha=0.5))
    ax.plot([], [], "--", color="k", alpha=0.5, lw=1.0, label=f"relay's final reach delta_r = {delta_r:g} m")
    ax.plot([], [], ":", color="tab:green", label=f"sensed within d_osens = {d_osens:g} m")
    ax.set(xlim=(x0, x1), ylim=(y0, y1), xlabel="x (m)", ylabel="y (m)", aspect="equal",
           title="Paths, obstacles and target regions")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)  # beside the world, not on it
    paths.append(save_figure(fig, out_dir / f"{name}_paths", plot_format, dpi=120, bbox_inches="tight"))

    fig, ax = plt.subplots(figsize=(7, 3.5))
    d = relay_sensor_distances(record, planar=True)
    for j, r in enumerate(record.relays):
        for i, s in enumerate(record.sensors):
            ax.plot(t, d[:, j, i], lw=1.0, label=f"{r}-{s}")
    ax.axhline(delta_r, color="r", ls="--", label=f"delta_r = {delta_r:g} m")
    if record.start_us is not None:
        ax.axvline(record.start_us / 1e6, color="0.6", ls=":", label="mission start")
    for k, (label, t_mark) in enumerate((marks or {}).items()):
        ax.axvline(t_mark, color="tab:green", ls="-.", lw=0.8, label="target first sensed" if k == 0 else None)
        ax.annotate(label, (t_mark, 0.05), rotation=90, fontsize=8, color="tab:green")
    ax.set(xlabel="sim time t (s)", ylabel="x-y distance (m)", ylim=(0, max(1.2 * delta_r, float(np.nanmax(d)))),
           title="Relay-sensor distance")
    ax.legend(fontsize=8, ncol=2, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    paths.append(save_figure(fig, out_dir / f"{name}_distances", plot_format, dpi=120, bbox_inches="tight"))
    return paths
