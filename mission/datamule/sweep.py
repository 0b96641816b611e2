"""Fig. 4.11: ``optical-tracking`` from 12 initial transmitter-receiver distances.

``python -m mission.datamule.sweep --out DIR [--seed S] [--bus]`` runs the bundled
``optical-tracking-sweep`` scenario once per initial distance d_o = k d_C / 4, k = 1..12
(Sec. 4.2.5), each a real ``skyground run ... --set tx.position=[x, y, z]`` (in-process
unless ``--bus``), into ``DIR/d-<k>``, and writes ``DIR/sweep.json`` (per distance: the
start, t_s, downlink and uplink min / mean / std after t_s) and ``DIR/fig4_11.png``.

The starts are not given in the dissertation ("randomly different initial positions",
none inside the initial cone). Ours (decision R2): azimuth uniform in [0, 2 pi), elevation
above the receiver uniform in [10, 40] deg (below the 45 deg cone half-angle, so no start
is inside the cone, and at least 10 deg so the quadrotor starts off the ground), from
``numpy.random.default_rng(S)`` (``--seed``, default 0); the receiver starts at the origin,
heading 45 deg, as in the first set. Every run uses the scenario's own seed, as the
dissertation keeps "the rest of the simulation parameters" the same.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from channel.cone import connectivity_cone
from channel.params import OpticalParams, load

SCENARIO = "optical-tracking-sweep"
DISTANCES = 12


def start_positions(seed: int = 0, slant_height_m: float | None = None) -> list[tuple[float, list[float]]]:
    """(d_o, [x, y, z]) for d_o = k d_C / 4, k = 1..12 (module docstring), m, ENU."""
    if slant_height_m is None:
        slant_height_m = connectivity_cone(load(OpticalParams, "optical_table_4_1", {}), 10e6,
                                           math.radians(25.0)).slant_height_m
    rng = np.random.default_rng(seed)
    starts = []
    for k in range(1, DISTANCES + 1):
        d = k * slant_height_m / 4.0
        azimuth = rng.uniform(0.0, 2.0 * math.pi)
        elevation = math.radians(rng.uniform(10.0, 40.0))
        starts.append((d, [round(d * math.cos(elevation) * math.cos(azimuth), 4),
                           round(d * math.cos(elevation) * math.sin(azimuth), 4),
                           round(d * math.sin(elevation), 4)]))
    return starts


def run_sweep(out: Path, seed: int = 0, in_process: bool = True, scenario: str = SCENARIO) -> dict:
    """Run the twelve distances into ``out``; the sweep's figures (also ``out/sweep.json``)."""
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for k, (d, position) in enumerate(start_positions(seed), start=1):
        folder = out / f"d-{k:02d}"
        cmd = [sys.executable, "-m", "bridge", "run", scenario, "--no-progress", "--out", str(folder),
               "--set", f"tx.position=[{position[0]}, {position[1]}, {position[2]}]"]
        result = subprocess.run(cmd + (["--in-process"] if in_process else []), capture_output=True,
                                text=True, timeout=1800)
        row = {"k": k, "d_o_m": round(d, 4), "start_m": position, "exit_code": result.returncode}
        if result.returncode == 0:
            s = json.loads((folder / "summary.json").read_text())["participants"]["track"]
            row.update(t_s=s["t_s"], downlink=s["downlink"], uplink=s["uplink"],
                       pointing_error_after_t_s_deg=s["pointing_error_after_t_s_deg"])
        else:
            row["error"] = result.stderr.strip().splitlines()[-1:] or ["(no output)"]
        rows.append(row)
    report = {"scenario": scenario, "seed": seed, "in_process": in_process, "runs": rows}
    (out / "sweep.json").write_text(json.dumps(report, indent=2) + "\n")
    write_fig_4_11(rows, out / "fig4_11.png")
    return report


def write_fig_4_11(rows: list[dict], path: Path) -> None:
    """t_s, mean +- std and min of the downlink bit rate per initial distance (Fig. 4.11)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("t_s") is not None]
    d = np.array([r["d_o_m"] for r in ok])
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    axes[0].plot(d, [r["t_s"] for r in ok], "bo-")
    axes[0].set(xlabel="d_o (m)", ylabel="t_s (s)", title="(a) time to stay in the cone")
    axes[1].errorbar(d, [r["downlink"]["mean_mbps"] for r in ok], yerr=[r["downlink"]["std_mbps"] for r in ok],
                     fmt="bx", capsize=3)
    axes[1].set(xlabel="d_o (m)", ylabel="Mbit/s", title="(b) downlink mean and std after t_s")
    axes[2].plot(d, [r["downlink"]["min_mbps"] for r in ok], "bo-")
    axes[2].axhline(10.0, color="k", ls="-.")
    axes[2].set(xlabel="d_o (m)", ylabel="Mbit/s", title="(c) downlink minimum after t_s (cf. Fig. 4.11)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mission.datamule.sweep", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder of the twelve runs")
    parser.add_argument("--seed", type=int, default=0, help="seed of the start positions")
    parser.add_argument("--bus", action="store_true", help="multi-process bus (default: in-process)")
    args = parser.parse_args(argv)
    report = run_sweep(args.out, args.seed, not args.bus)
    for r in report["runs"]:
        down = r.get("downlink") or {}
        print(f"d_o {r['d_o_m']:6.3f} m  t_s {r.get('t_s')}  downlink min {down.get('min_mbps')} "
              f"mean {down.get('mean_mbps')} std {down.get('std_mbps')} Mbit/s")
    return 0 if all(r.get("t_s") is not None for r in report["runs"]) else 1


if __name__ == "__main__":
    sys.exit(main())
