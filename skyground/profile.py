"""``python -m skyground.profile SCENARIO``: where an in-process run's time goes, by concern.

The scenario runs on the in-process bus (:class:`bridge.local_bus.LocalBus`) for ``--sim-s``
simulated seconds, its step loop under cProfile (mounting, finish and plots left out). Each
function's own time is charged to a concern by the file it is in (:data:`CONCERNS`: physics,
realism models, MAVLink, the flight controller, state codecs, frames, bus routing, channel,
mission logic, file output); the own time of code outside the project (numpy, builtins)
goes to the project functions that called it, in proportion to what each call cost
(cProfile's per-caller figures), so ``np.linalg.norm`` inside the quadrotor step counts as
physics. pymavlink is its own concern (MAVLink encode and decode). The table lists each
concern's share and its top functions by own time; docs/performance.md shows it per mission.
The profiler slows the run down about threefold; the shares are what to read.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import sys
import tempfile
import time
from pathlib import Path

import skyground  # noqa: F401  (installs the bundled scenarios)
from bridge import scenario as scenarios
from bridge.local_bus import LocalBus

# concern: path fragments of the files whose own time is charged to it (first match wins)
_MAV = "/vehicles/mav/"
CONCERNS = (
    ("file output", ("/vehicles/records", "/bridge/records", "/bridge/timeseries", "/bridge/recording",
                     _MAV + "tlog", "/bridge/figure_files")),
    ("MAVLink encode/decode", ("/pymavlink/", *(_MAV + m for m in (
        "codec", "endpoint", "outbox", "telemetry", "streams", "client", "dispatch", "handlers",
        "signing", "link_replies", "types")))),
    ("flight controller (FCU loops)", (_MAV, "/vehicles/attitude_control")),
    ("realism models", ("/vehicles/realism", "/vehicles/noise/", "/vehicles/battery")),
    ("physics", ("/vehicles/quadrotor.py", "/vehicles/quadrotor_scalar", "/vehicles/rover.py",
                 "/vehicles/rover_carried", "/vehicles/load", "/vehicles/rotor", "/vehicles/so3",
                 "/vehicles/batch", "/vehicles/point_mass")),
    ("vehicle participants (glue)", ("/vehicles/",)),
    ("state encode/decode", ("/bridge/schemas/",)),
    ("frames and rotations", ("/bridge/geometry/",)),
    ("channel", ("/channel/",)),
    ("bus routing (in process)", ("/bridge/",)),
    ("mission logic", ("/mission/",)),
)
OTHER = "other (outside the project, unattributed)"


def concern_of(filename: str) -> str | None:
    """The concern of code in ``filename``; None outside the project and pymavlink."""
    for concern, fragments in CONCERNS:
        if any(fragment in filename for fragment in fragments):
            return concern
    return None


def _label(func: tuple) -> str:
    filename, line, name = func
    for root in ("/bridge/", "/vehicles/", "/channel/", "/mission/", "/pymavlink/", "/numpy/"):
        if root in filename:
            return f"{root[1:]}{filename.split(root, 1)[1]}:{line}({name})"
    return f"{filename}:{line}({name})"


def attribute(stats: pstats.Stats) -> tuple[dict[str, float], dict[tuple, float]]:
    """Own time per concern, s, and per project function (own time plus what it called
    outside the project), s."""
    table = stats.stats  # func -> (cc, nc, tt, ct, callers{caller: (cc, nc, tt, ct)})
    shares: dict[tuple, dict[tuple, float]] = {}  # func -> the project functions its time goes to

    def share_of(func: tuple) -> dict[tuple, float]:
        if func in shares:
            return shares[func]
        shares[func] = {func: 1.0}  # itself while in progress (a cycle) or with no caller to charge
        callers = {caller: figures for caller, figures in table.get(func, (0, 0, 0.0, 0.0, {}))[4].items()
                   if caller != func}  # a recursive function's time goes to its first caller
        total = sum(figures[2] for figures in callers.values())  # its own time under each caller
        if concern_of(func[0]) is None and total > 0:
            split: dict[tuple, float] = {}
            for caller, figures in callers.items():
                for target, part in share_of(caller).items():
                    split[target] = split.get(target, 0.0) + part * figures[2] / total
            shares[func] = split
        return shares[func]

    charged: dict[tuple, float] = {}
    for func, (_, _, own, _, _) in table.items():
        for target, part in share_of(func).items():
            charged[target] = charged.get(target, 0.0) + own * part
    concerns: dict[str, float] = {}
    for func, seconds in charged.items():
        name = concern_of(func[0]) or OTHER
        concerns[name] = concerns.get(name, 0.0) + seconds
    return concerns, charged


def profile_run(name: str, sim_s: float, top: int = 5) -> dict:
    """Run ``name`` in process for ``sim_s`` simulated seconds under cProfile; the table."""
    scenario = scenarios.apply_overrides(scenarios.load(name), [f"duration_s={sim_s}"])
    profiler = cProfile.Profile()
    with tempfile.TemporaryDirectory(prefix="skyground-profile-") as tmp:
        bus = LocalBus(scenario, Path(tmp) / "run")
        bus.start()
        start = time.perf_counter()
        profiler.enable()  # the step loop only: mounting, finish and plots are left out
        try:
            while not bus.ended:
                bus.step()
        finally:
            profiler.disable()
            wall = time.perf_counter() - start
            outcome = bus.finish()
    if outcome.error:
        raise RuntimeError(f"{name}: {outcome.error}")
    concerns, charged = attribute(pstats.Stats(profiler))
    total = sum(concerns.values())
    by_concern = {}
    for concern, seconds in sorted(concerns.items(), key=lambda kv: -kv[1]):
        funcs = sorted((f for f in charged if (concern_of(f[0]) or OTHER) == concern), key=lambda f: -charged[f])
        by_concern[concern] = {"share": round(seconds / total, 3), "seconds": round(seconds, 3),
                               "top": {_label(f): round(charged[f], 3) for f in funcs[:top]}}
    return {"scenario": name, "sim_s": sim_s, "rtf_profiled": round(sim_s / wall, 2),
            "profiled_s": round(total, 3), "concerns": by_concern}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m skyground.profile", description=__doc__.split("\n")[0])
    parser.add_argument("scenario", help="bundled scenario name or TOML file")
    parser.add_argument("--sim-s", type=float, default=5.0, help="simulated seconds (default 5)")
    parser.add_argument("--top", type=int, default=5, help="functions listed per concern (default 5)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    args = parser.parse_args(argv)
    report = profile_run(args.scenario, args.sim_s, args.top)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"{report['scenario']}: {args.sim_s} s simulated in process, rtf {report['rtf_profiled']} "
          f"under the profiler; {report['profiled_s']} s of own time in the step loop")
    for concern, row in report["concerns"].items():
        print(f"{row['share'] * 100:5.1f} %  {concern}")
        for label, seconds in row["top"].items():
            print(f"           {seconds:7.3f} s  {label}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
