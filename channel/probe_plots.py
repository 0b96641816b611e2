"""The figure a traffic probe writes at the end of its run: what its radio heard.

``<name>_link.png`` (matplotlib, Agg), from the probe's own CSVs, with one panel per thing
the probe saw, on one time axis (s sim time):

- the RSS of each watched neighbour (``<name>_rss.csv``, dBW), the steps the channel
  reported the pair not connected (RSS below its threshold v) shaded;
- the payload bytes received so far (its slope is the goodput), per medium;
- each payload's delay through the channel (delivery minus send, ms), marked by its hops.
"""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bridge.figure_files import DEFAULT_PLOT_FORMAT, save_figure  # noqa: E402


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _disconnected_spans(t: np.ndarray, connected: np.ndarray, dt: float) -> list[tuple[float, float]]:
    """``[start, end)`` of each run of steps with ``connected`` false."""
    spans, start = [], None
    for ti, ok in zip(t, connected):
        if not ok and start is None:
            start = ti
        elif ok and start is not None:
            spans.append((start, ti))
            start = None
    if start is not None:
        spans.append((start, t[-1] + dt))
    return spans


def _rss_panel(ax, rss: list[dict[str, str]]) -> None:
    for nb in sorted({r["neighbour"] for r in rss}):
        mine = [r for r in rss if r["neighbour"] == nb]
        t = np.array([float(r["measured_t_s"]) for r in mine])
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        line, = ax.plot(t, [float(r["pair_rss_dbw"]) for r in mine], lw=0.8, label=f"from {nb}")
        for a, b in _disconnected_spans(t, np.array([r["connected"] == "1" for r in mine]), dt):
            ax.axvspan(a, b, color=line.get_color(), alpha=0.12, lw=0)
    ax.set_ylabel("RSS (dBW)")
    ax.legend(loc="upper right", fontsize=8, title="shaded: not connected", title_fontsize=7)


def _received_panel(ax, rx: list[dict[str, str]], t_end: float) -> None:
    t = np.array([float(r["delivered_t_s"]) for r in rx])
    size = np.array([int(r["size_bytes"]) for r in rx], float)
    scale, unit = (1e6, "MB") if size.sum() >= 1e6 else (1e3, "kB")
    for medium in sorted({r["medium"] for r in rx}):
        mask = np.array([r["medium"] == medium for r in rx])
        total = np.cumsum(size[mask]) / scale
        ax.step(np.r_[0.0, t[mask], t_end], np.r_[0.0, total, total[-1]], where="post", label=medium)
    ax.set_ylabel(f"received ({unit})")
    ax.legend(loc="lower right", fontsize=8)


def _delay_panel(ax, rx: list[dict[str, str]]) -> None:
    hops = np.array([int(r["hops"]) for r in rx])
    t = np.array([float(r["delivered_t_s"]) for r in rx])
    delay_ms = 1e3 * (t - np.array([float(r["sent_t_s"]) for r in rx]))
    for h in sorted(set(hops)):
        ax.plot(t[hops == h], delay_ms[hops == h], ".", ms=3, label=f"{h} hop{'' if h == 1 else 's'}")
    ax.set_ylabel("delay (ms)")
    ax.legend(loc="center right", fontsize=8)  # between the hop counts' delay bands


def write_link_plot(out_dir: Path, name: str, t_end_s: float, plot_format: str = DEFAULT_PLOT_FORMAT) -> Path | None:
    """``<name>_link`` (a ``plot_format`` file) from ``<name>_rx.csv`` and ``<name>_rss.csv``;
    ``None`` if both are empty."""
    out_dir = Path(out_dir)
    rss = _rows(out_dir / f"{name}_rss.csv")
    rx = _rows(out_dir / f"{name}_rx.csv")
    panels = ([lambda ax: _rss_panel(ax, rss)] if rss else []) + (
        [lambda ax: _received_panel(ax, rx, t_end_s), lambda ax: _delay_panel(ax, rx)] if rx else [])
    if not panels:
        return None
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(7, 2.2 * len(panels) + 0.6),
                             squeeze=False, constrained_layout=True)
    for ax, panel in zip(axes[:, 0], panels):
        panel(ax)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t (s, sim time)")
    axes[-1, 0].set_xlim(0.0, t_end_s)
    fig.suptitle(f"{name}: what its radio received")
    return save_figure(fig, out_dir / f"{name}_link", plot_format)
