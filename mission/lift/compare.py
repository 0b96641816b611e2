"""The comparisons of Sec. 2.5.2 and 2.6.3, seed by seed, over ``skyground trials`` sweeps.

    skyground trials lift --seeds 0-19 --in-process --out runs/t/lift
    ... the same for lift-no-switching, lift-no-viapoint, lift-unknown-mass, lift-no-estimator
    skyground trials lift --seeds 0 --in-process --set quad1.realism=ideal --out runs/t/lift-ideal
    python -m mission.lift.compare runs/t          # or --json

reads each sweep's ``aggregate.json`` (bridge.aggregate) and reports, for every claim of
the dissertation, in how many seeds it holds and the distribution of the figures behind
it: Experiment 1's tracking and final load errors within the bounds of Fig. 2.15 and
against the same scenario on the ``ideal`` profile (``lift-ideal``, seed-independent),
Experiment 2 raising later than Experiment 1, Experiment 3 swinging more, the estimate
within 5 % of m_q + m_l, the no-estimator run not lifting. A sweep that is missing is
reported as such; the claims that need it are skipped.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

SYSTEM_MASS_KG = 0.531 + 0.178  # m_q + m_l, Sec. 2.6.2
SCENARIOS = ("lift", "lift-no-switching", "lift-no-viapoint", "lift-unknown-mass", "lift-no-estimator",
             "lift-ideal")
_LIFT = "participants.lift."


def read_sweep(folder: Path) -> dict[str, dict[int, float]]:
    """Every metric of a sweep's aggregate.json as {metric: {seed: value}} (lift metrics only)."""
    aggregate = json.loads((folder / "aggregate.json").read_text())
    seeds = aggregate["seeds"]
    out = {}
    for name, figures in aggregate["metrics"].items():
        if name.startswith(_LIFT) and len(figures["values"]) == len(seeds):
            out[name[len(_LIFT):]] = dict(zip(seeds, figures["values"]))
    return out


def _stats(values: Sequence[float]) -> dict:
    values = [float(v) for v in values]
    return {"median": round(statistics.median(values), 4), "min": round(min(values), 4),
            "max": round(max(values), 4)}


def _claim(text: str, seeds: Sequence[int], holds: Callable[[int], bool], figures: dict) -> dict:
    held = [s for s in seeds if holds(s)]
    return {"claim": text, "holds": len(held), "of": len(seeds),
            "fails_for_seeds": [s for s in seeds if s not in held], "figures": figures}


def compare(sweeps: dict[str, dict[str, dict[int, float]]]) -> list[dict]:
    """The claims that the given sweeps ({scenario: read_sweep(...)}) allow, seed by seed."""
    claims = []
    one = sweeps.get("lift")
    if one is not None:
        seeds = sorted(one["max_quad_pos_error_m[0]"])
        ex, ey, ez = (one[f"max_quad_pos_error_m[{i}]"] for i in range(3))
        fx, fy, fz = (one[f"final_load_error_m[{i}]"] for i in range(3))
        claims.append(_claim(
            "Exp. 1: max quadrotor position error 1-5 cm in x and y, < 3 cm in z (Fig. 2.15(a))", seeds,
            lambda s: 0.01 <= ex[s] <= 0.05 and 0.01 <= ey[s] <= 0.05 and ez[s] < 0.03,
            {"x_m": _stats(ex.values()), "y_m": _stats(ey.values()), "z_m": _stats(ez.values())}))
        claims.append(_claim(
            "Exp. 1: load lifted, final error < 10 cm in x, y and < 5 cm in z (Fig. 2.15(c))", seeds,
            lambda s: bool(one["lifted"][s]) and abs(fx[s]) < 0.1 and abs(fy[s]) < 0.1 and abs(fz[s]) < 0.05,
            {"x_m": _stats(fx.values()), "y_m": _stats(fy.values()), "z_m": _stats(fz.values())}))
        ideal = sweeps.get("lift-ideal")
        if ideal is not None:
            ideal_xy = max(statistics.median(ideal[f"max_quad_pos_error_m[{i}]"].values()) for i in (0, 1))
            ideal_switches = statistics.median(ideal["mode_switches"].values())
            switches = one["mode_switches"]
            claims.append(_claim(
                f"Exp. 1: x and y errors at least twice ideal's {ideal_xy:.4f} m", seeds,
                lambda s: min(ex[s], ey[s]) >= 2 * ideal_xy, {"x_m": _stats(ex.values()), "y_m": _stats(ey.values())}))
            claims.append(_claim(
                f"Exp. 1: Setup/Pull chatter, more mode switches than ideal's {ideal_switches:g} (Fig. 2.14(b))",
                seeds, lambda s: switches[s] > ideal_switches, {"mode_switches": _stats(switches.values())}))
        mass = one["estimated_mass_kg"]
        claims.append(_claim(
            "Exp. 1: mass estimate within 5 % of m_q + m_l after Raise", seeds,
            lambda s: abs(mass[s] / SYSTEM_MASS_KG - 1) < 0.05, {"estimate_kg": _stats(mass.values())}))
    two = sweeps.get("lift-no-switching")
    if one is not None and two is not None:
        seeds = sorted(set(one["raise_after_start_s"]) & set(two["raise_after_start_s"]))
        t1, t2 = one["raise_after_start_s"], two["raise_after_start_s"]
        claims.append(_claim(
            "Exp. 2 (no switching) raises later than Exp. 1", seeds, lambda s: t2[s] > t1[s],
            {"exp1_raise_after_start_s": _stats([t1[s] for s in seeds]),
             "exp2_raise_after_start_s": _stats([t2[s] for s in seeds])}))
    three = sweeps.get("lift-no-viapoint")
    if one is not None and three is not None:
        swing = {name: {s: max(sweep["max_load_swing_m[0]"][s], sweep["max_load_swing_m[1]"][s])
                        for s in sweep["max_load_swing_m[0]"]} for name, sweep in (("1", one), ("3", three))}
        seeds = sorted(set(swing["1"]) & set(swing["3"]))
        claims.append(_claim(
            "Exp. 3 (no via point) swings the load more than Exp. 1", seeds,
            lambda s: swing["3"][s] > swing["1"][s],
            {"exp1_swing_m": _stats([swing["1"][s] for s in seeds]),
             "exp3_swing_m": _stats([swing["3"][s] for s in seeds])}))
    unknown = sweeps.get("lift-unknown-mass")
    if unknown is not None:
        mass = unknown["estimated_mass_kg"]
        seeds = sorted(mass)
        claims.append(_claim(
            "Sec. 2.5.2: estimate within 5 % of m_q + m_l after Raise, load lifted", seeds,
            lambda s: abs(mass[s] / SYSTEM_MASS_KG - 1) < 0.05 and bool(unknown["lifted"][s]),
            {"estimate_kg": _stats(mass.values())}))
    blind = sweeps.get("lift-no-estimator")
    if blind is not None:
        seeds = sorted(blind["lifted"])
        claims.append(_claim(
            "Sec. 2.5.2 / Fig. 2.11: without the estimator the load is not lifted", seeds,
            lambda s: not blind["lifted"][s],
            {"final_load_z_error_m": _stats(blind["final_load_error_m[2]"].values())}))
    return claims


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mission.lift.compare", description=__doc__.split("\n")[0])
    parser.add_argument("folder", type=Path, help="folder holding one sweep folder per scenario, named as the scenario")
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    sweeps, missing = {}, []
    for name in SCENARIOS:
        path = args.folder / name
        if (path / "aggregate.json").is_file():
            sweeps[name] = read_sweep(path)
        else:
            missing.append(name)
    if not sweeps:
        print(f"{args.folder}: no sweep of {', '.join(SCENARIOS)} (each in <folder>/<scenario>/aggregate.json)",
              file=sys.stderr)
        return 2
    claims = compare(sweeps)
    if args.json:
        print(json.dumps({"claims": claims, "missing": missing}, indent=2))
        return 0
    for claim in claims:
        print(f"{claim['holds']:>3}/{claim['of']:<3} {claim['claim']}")
        for name, figures in claim["figures"].items():
            print(f"          {name}: median {figures['median']}, range {figures['min']} .. {figures['max']}")
        if claim["fails_for_seeds"]:
            print(f"          fails for seeds {claim['fails_for_seeds']}")
    for name in missing:
        print(f"  (no sweep of {name})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
