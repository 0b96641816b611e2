"""Fig. 4.11 from a sweep of ``optical-tracking-sweep``: one trial per initial distance.

Run the 12 distances with the trials tooling, then build the figure and its table::

    skyground trials optical-tracking-sweep --seeds 1-12 --out sweeps/fig4_11
    python -m mission.datamule.sweep sweeps/fig4_11

Seed s flies the transmitter to d_o = k d_C / 4, k = (s - 1) mod 12 + 1, in a random
direction before the receiver starts (:mod:`mission.datamule.staging`); seeds 13-24 are
a second draw of the 12 distances, and so on. This reads every ``seed-*/summary.json`` of
the folder and writes ``fig4_11.json`` (per trial: k, d_o, start, t_s after the receiver's
start, downlink and
uplink min / mean / std after t_s, pointing error) and ``fig4_11.png`` (Fig. 4.11 (a)-(c);
``--plot-format pdf|svg`` for another file type).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from bridge.figure_files import DEFAULT_PLOT_FORMAT, add_plot_format_argument, save_figure


def collect(folder: Path, participant: str = "track") -> list[dict]:
    """One row per completed trial of ``folder``, sorted by d_o then seed."""
    rows = []
    for summary_path in sorted(Path(folder).glob("seed-*/summary.json")):
        summary = json.loads(summary_path.read_text())
        s = summary.get("participants", {}).get(participant)
        if not summary.get("completed") or not isinstance(s, dict) or not isinstance(s.get("start"), dict):
            continue
        start = s["start"]
        rows.append({"seed": int(summary_path.parent.name.removeprefix("seed-")), "k": start["k"],
                     "d_o_m": start["d_o_m"], "start_m": start["position_m"],
                     "t_s_after_start_s": s["t_s_after_start_s"],
                     "downlink": s["downlink"], "uplink": s["uplink"],
                     "pointing_error_after_t_s_deg": s["pointing_error_after_t_s_deg"]})
    return sorted(rows, key=lambda r: (r["d_o_m"], r["seed"]))


def write_fig_4_11(rows: list[dict], stem: Path, plot_format: str = DEFAULT_PLOT_FORMAT) -> Path:
    """t_s, mean +- std and min of the downlink bit rate per initial distance (Fig. 4.11)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["t_s_after_start_s"] is not None]
    d = np.array([r["d_o_m"] for r in ok])
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    axes[0].plot(d, [r["t_s_after_start_s"] for r in ok], "bo")
    axes[0].set(xlabel="d_o (m)", ylabel="t_s after the receiver's start (s)", title="(a) time to stay in the cone")
    axes[1].errorbar(d, [r["downlink"]["mean_mbps"] for r in ok], yerr=[r["downlink"]["std_mbps"] for r in ok],
                     fmt="bx", capsize=3)
    axes[1].set(xlabel="d_o (m)", ylabel="Mbit/s", title="(b) downlink mean and std after t_s")
    axes[2].plot(d, [r["downlink"]["min_mbps"] for r in ok], "bo")
    axes[2].axhline(10.0, color="k", ls="-.", label="B_min = 10 Mbit/s")
    axes[2].set(xlabel="d_o (m)", ylabel="Mbit/s", title="(c) downlink minimum after t_s")
    axes[2].legend(fontsize=9)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.14, top=0.9, wspace=0.28)
    return save_figure(fig, stem, plot_format, dpi=80)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mission.datamule.sweep", description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="the skyground trials folder of optical-tracking-sweep")
    add_plot_format_argument(parser)
    args = parser.parse_args(argv)
    rows = collect(args.folder)
    if not rows:
        print(f"python -m mission.datamule.sweep: no completed optical-tracking-sweep trial in {args.folder}",
              file=sys.stderr)
        return 2
    (args.folder / "fig4_11.json").write_text(json.dumps(rows, indent=2) + "\n")
    write_fig_4_11(rows, args.folder / "fig4_11", args.plot_format)
    for r in rows:
        down = r["downlink"]
        print(f"seed {r['seed']:3d}  d_o {r['d_o_m']:6.3f} m  t_s {r['t_s_after_start_s']}  "
              f"downlink min {down['min_mbps']} "
              f"mean {down['mean_mbps']} std {down['std_mbps']} Mbit/s")
    return 0 if all(r["t_s_after_start_s"] is not None for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
