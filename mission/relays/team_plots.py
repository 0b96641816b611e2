"""The figure of a several-relays run (Sec. 3.2.5): where the team went and how connected it stayed.

``<name>_connectivity`` (in the run's plot format): (a) the x-y paths of the ground sensors and of
the aerial relays among the obstacles and target regions of the world, with the relays'
final positions, as the 2-D views of Figs. 3.6-3.7; (b) the relative connectivity index c
(3.24) and the fraction of sensors in the base station's component over sim time, with
c = 1 and the learning's start marked (one run of Fig. 3.8). With a coalition
(``coalition-relays``) the team is the chosen one: the left-out vehicles are no part of it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402

from bridge.figure_files import DEFAULT_PLOT_FORMAT, save_figure  # noqa: E402
from mission.relays.obstacles import World  # noqa: E402


def write_team_figure(out_dir: Path, name: str, world: World, paths: dict[str, np.ndarray],
                      relays: tuple[str, ...], t_s: np.ndarray, c: np.ndarray, connected: np.ndarray,
                      sensors_total: int, start_s: float, plot_format: str = DEFAULT_PLOT_FORMAT) -> Path:
    """Write ``<name>_connectivity`` (module docstring) and return its path.

    Parameters
    ----------
    paths : dict of str to ndarray
        Body name -> its positions over the run, m, ENU, shape (T, 3).
    relays : tuple of str
        Which of ``paths`` are aerial relays (the others are ground sensors).
    t_s, c, connected : ndarray, shape (K,)
        Sim time, s; the index c (3.24); sensors in the base station's component.
    """
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.6), layout="constrained", width_ratios=(1, 1.25))
    ax = axes[0]
    x0, x1, y0, y1, _ = world.workspace
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", color="0.5", label="workspace"))
    for o in world.obstacles:
        ax.add_patch(Polygon(o.vertices, closed=True, color="0.45", alpha=0.8))
        ax.annotate(o.name, o.centre, ha="center", va="center", color="w", fontsize=8)
    for target in world.targets:
        ax.add_patch(Circle(target.centre, target.radius_m, color="tab:green", alpha=0.4))
        ax.annotate(target.name, target.centre, ha="center", va="center", fontsize=8)
    ax.plot(*world.base, "ks", ms=8, label="base station")
    for body, xyz in paths.items():
        aerial = body in relays
        line, = ax.plot(xyz[:, 0], xyz[:, 1], "--" if aerial else "-", lw=1.0 if aerial else 1.3,
                        label=f"{body} ({'aerial relay' if aerial else 'ground sensor'})")
        ax.plot(xyz[-1, 0], xyz[-1, 1], "^" if aerial else "o", ms=9 if aerial else 6, color=line.get_color(),
                mec="k" if aerial else None)
    ax.plot([], [], "^", color="0.5", mec="k", ms=9, label="relay's final position")
    # the workspace and every path: a vehicle that left the workspace stays in the picture
    points = np.concatenate([xyz[:, :2] for xyz in paths.values()] + [np.array([[x0, y0], [x1, y1]])])
    low, high = points.min(axis=0) - 0.15, points.max(axis=0) + 0.15
    ax.set(xlim=(low[0], high[0]), ylim=(low[1], high[1]), xlabel="x (m)", ylabel="y (m)", aspect="equal",
           title="(a) x-y paths among the obstacles and target regions")
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower left", fontsize=8, ncol=3)  # clear of the world

    ax = axes[1]
    ax.plot(t_s, c, "b-", lw=1.2, label="c (3.24)")
    ax.plot(t_s, connected / max(sensors_total, 1), "-", color="tab:orange", lw=1.0,
            label=f"fraction of the {sensors_total} sensors connected to the base")
    ax.axhline(1.0, color="k", ls=":", lw=0.8, label="c = 1: every sensor connected")
    ax.axvline(start_s, color="0.5", ls="--", lw=0.8, label=f"learning starts ({start_s:g} s)")
    ax.set(xlabel="sim time t (s)", ylabel="c, fraction", ylim=(0.0, 1.15),
           title="(b) relative connectivity index")
    ax.legend(loc="center right", fontsize=8)  # c and the fraction run along 1 and 0
    ax.grid(alpha=0.3)
    fig.suptitle(f"{name}: the team's paths and its connectivity")
    return save_figure(fig, Path(out_dir) / f"{name}_connectivity", plot_format)
