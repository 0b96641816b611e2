"""The picture of a full-mission run: ``<name>_map`` (in the run's plot format).

Top: the x-y map: the world's workspace, obstacles and target regions, the base station,
the path of every body (quadrotors dashed, ground vehicles solid, the end of each path
marked), and the channel's RF links (3.22) every ``links_every_s`` (at most 40 such
times, evenly spread), each a thin segment between its two ends coloured by the time it
was up. Beneath it, on the same run's time
axis: one bar per phase participant from its ``started`` to its ``done`` (green) or
``failed`` (red) or the end of the run (grey: still running), the planner's decisions as
ticks (the coalition, each re-plan with its reason), and the team's connectivity index c
(3.24) while the sensor is deployed, on its own axis below.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402

from bridge.figure_files import DEFAULT_PLOT_FORMAT, save_figure  # noqa: E402
from bridge.schemas.state import BodyKind  # noqa: E402

# the relays' worlds are data files: read here as data, not imported as that mission's code
WORLDS = Path(__file__).resolve().parent.parent / "relays" / "worlds"
_BAR = {"done": "tab:green", "failed": "tab:red", "started": "0.6"}
MAX_LINK_SAMPLES = 40  # times at which the RF links are drawn, at most


def read_world(name: str) -> dict:
    """The world ``name`` (a file of mission/relays/worlds, or a TOML path) as its tables:
    ``workspace``, ``base``, ``obstacles`` (``name``, ``vertices``), ``targets``
    (``name``, ``centre``, ``radius_m``)."""
    path = WORLDS / f"{name}.toml" if (WORLDS / f"{name}.toml").is_file() else Path(name)
    return tomllib.loads(path.read_text())


def _draw_world(ax, world: dict) -> None:
    x0, x1, y0, y1 = world["workspace"][:4]
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", color="0.5", label="workspace"))
    for o in world.get("obstacles", ()):
        v = np.asarray(o["vertices"], dtype=float)
        centre = v.mean(axis=0)
        order = np.argsort(np.arctan2(v[:, 1] - centre[1], v[:, 0] - centre[0]))
        ax.add_patch(Polygon(v[order], closed=True, color="0.45", alpha=0.8))
        ax.annotate(o["name"], centre, ha="center", va="center", color="w", fontsize=8)
    for t in world.get("targets", ()):
        ax.add_patch(Circle(t["centre"], t["radius_m"], color="tab:green", alpha=0.35))
        ax.annotate(t["name"], t["centre"], ha="center", va="center", fontsize=8)


def write_map(out_dir: Path, name: str, world: dict, paths: dict[str, np.ndarray], kinds: dict[str, int],
              links: list[tuple[float, np.ndarray, np.ndarray]], phases: list[dict], decisions: list[dict],
              c: list[tuple[float, float]], end_s: float, plot_format: str = DEFAULT_PLOT_FORMAT,
              title: str = "") -> Path:
    """Write ``<name>_map`` (module docstring) and return its path.

    Parameters
    ----------
    paths : dict of str to ndarray
        Body -> rows (t_s, x, y, z), m, ENU, shape (T, 4).
    kinds : dict of str to int
        Body -> its :class:`bridge.schemas.state.BodyKind`.
    links : list of (t_s, ndarray, ndarray)
        Each RF link up at t_s, from its two ends' x-y, m.
    phases : list of dict
        ``participant``, ``phase``, ``started_s``, ``ended_s``, ``event`` per phase participant.
    decisions : list of dict
        The planner's revisions: ``t_s``, ``what``, ``revision``, ``reason``.
    c : list of (t_s, float)
        The team's connectivity index (3.24) while the sensor is deployed.
    title : str
        What the figure is of (the scenario's name; default ``name``).
    """
    fig, (ax, bars, index) = plt.subplots(3, 1, figsize=(11, 13), layout="constrained", height_ratios=(3, 1.1, 0.5))
    _draw_world(ax, world)
    times = sorted({t for t, _, _ in links})
    if len(times) > MAX_LINK_SAMPLES:  # a long run: evenly spaced samples, so the map stays readable
        kept = set(times[::math.ceil(len(times) / MAX_LINK_SAMPLES)])
        links = [link for link in links if link[0] in kept]
    if links:
        segments = np.array([[a, b] for _, a, b in links])
        lines = LineCollection(segments, cmap="viridis", linewidths=0.6, alpha=0.25)
        lines.set_array(np.array([t for t, _, _ in links]))
        lines.set_clim(0.0, max(end_s, 1e-9))
        ax.add_collection(lines)
        fig.colorbar(lines, ax=ax, location="bottom", shrink=0.5, label="RF link up at sim time t (s)")
    ax.plot(*world["base"], "ks", ms=9, label="base station")
    for body, rows in sorted(paths.items()):
        kind = kinds.get(body)
        if kind in (BodyKind.BASE_STATION, BodyKind.SENSOR):
            continue
        aerial = kind == BodyKind.QUADROTOR
        moved = np.ptp(rows[:, 1:3], axis=0).max() > 0.05
        line, = ax.plot(rows[:, 1], rows[:, 2], "--" if aerial else "-", lw=1.0 if aerial else 1.4,
                        alpha=1.0 if moved else 0.5, label=f"{body}" + ("" if moved else " (stayed)"))
        ax.plot(rows[-1, 1], rows[-1, 2], "^" if aerial else "o", ms=8 if aerial else 6, color=line.get_color(),
                mec="k" if aerial else None)
    x0, x1, y0, y1 = world["workspace"][:4]
    points = np.concatenate([rows[:, 1:3] for rows in paths.values()] + [np.array([[x0, y0], [x1, y1]])])
    low, high = points.min(axis=0) - 0.2, points.max(axis=0) + 0.2
    ax.set(xlim=(low[0], high[0]), ylim=(low[1], high[1]), xlabel="x (m)", ylabel="y (m)", aspect="equal",
           title="paths (quadrotors dashed, ground vehicles solid; end ▲ / ●) and the RF links over time")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)

    for row, p in enumerate(phases):
        start = p["started_s"]
        if start is None:
            continue
        end = p["ended_s"] if p["ended_s"] is not None else end_s
        bars.barh(row, max(end - start, end_s * 2e-3), left=start, height=0.6, color=_BAR.get(p["event"], "0.6"))
        bars.annotate(p["event"], (end, row), xytext=(-3, 0), textcoords="offset points", ha="right", va="center",
                      fontsize=8, color="w")
    bars.set_yticks(range(len(phases)), [f"{p['participant']} ({p['phase']})" for p in phases], fontsize=8)
    for d in decisions:
        bars.axvline(d["t_s"], color="tab:purple", lw=1.0, ls=":")
        label = f"{d['what']} r{d['revision']}" + ("" if d["what"] == "coalition" else f": {d['reason']}")
        if len(label) > 34:  # the whole reason is in summary.json; the tick names it
            label = label[:33] + "…"
        bars.annotate(label, (d["t_s"], 0.98), xycoords=("data", "axes fraction"), rotation=90, va="top",
                      ha="right", fontsize=7, color="tab:purple")
    bars.set(xlim=(0.0, end_s), ylim=(-0.7, max(len(phases), 1) - 0.3),
             title="phases (green done, red failed, grey running) and the planner's decisions (ticks)")
    bars.grid(axis="x", alpha=0.3)
    if c:
        t, v = np.array(c).T
        index.plot(t, v, "b-", lw=1.0, drawstyle="steps-post")
    index.set(xlim=(0.0, end_s), ylim=(-0.05, 1.1), xlabel="sim time t (s)", ylabel="c (3.24)",
              title="the team's connectivity index (base, sensor, relays) while the sensor is deployed")
    index.grid(alpha=0.3)
    fig.suptitle(f"{title or name}: the full mission")
    return save_figure(fig, Path(out_dir) / f"{name}_map", plot_format)
