"""Link-budget calculator: ``skyground link optical|rf``, printing JSON.

``skyground link optical --bitrate 10e6 --pointing-error-deg 25 [--ber 1e-4]`` gives the
range (4.10) and the connectivity cone (4.11) with Table 4.1 defaults;
``skyground link rf --distance 3`` gives the RSS (4.35)-(4.36) with Table 4.3 defaults.
Every parameter of the preset can be overridden by its own option. Standalone:
``python -m channel.link_budget optical --bitrate 10e6 --pointing-error-deg 25``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from typing import Any

import numpy as np

from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_OK
from channel.cone import connectivity_cone
from channel.params import OpticalParams, RfParams, load_optical, load_rf
from channel.rf import path_loss_db, reference_path_loss_db, rss_db


def optical_budget(params: OpticalParams, bitrate_bps: float, pointing_error_deg: float,
                   ber: float | None = None) -> dict[str, float]:
    """Range and connectivity cone for a bit rate and pointing error, (4.10)-(4.11)."""
    ber = params.ber if ber is None else ber
    cone = connectivity_cone(params, bitrate_bps, np.deg2rad(pointing_error_deg), ber)
    return {"range_m": cone.slant_height_m, "cone_height_m": cone.height_m,
            "cone_radius_m": cone.radius_m, "bitrate_bps": bitrate_bps,
            "pointing_error_deg": pointing_error_deg, "ber": ber,
            "fov_half_angle_deg": params.fov_half_angle_deg}


def rf_budget(params: RfParams, distance_m: float, g_tx_db: float = 0.0,
              g_rx_db: float = 0.0) -> dict[str, float]:
    """Noise-free RSS at a distance, dBW, (4.35)-(4.36); the threshold margin of (3.22)."""
    rss = float(rss_db(distance_m, params, g_tx_db, g_rx_db))
    return {"rss_db": rss, "distance_m": distance_m,
            "path_loss_db": float(path_loss_db(distance_m, params)) - g_tx_db - g_rx_db,
            "reference_loss_db": float(reference_path_loss_db(params, g_tx_db, g_rx_db)),
            "threshold_db": params.rss_threshold_db,
            "margin_db": rss - params.rss_threshold_db}


def _add_overrides(parser: argparse.ArgumentParser, cls: type) -> None:
    group = parser.add_argument_group(f"{cls.__name__} overrides (default: the preset)")
    for f in dataclasses.fields(cls):
        group.add_argument(f"--{f.name.replace('_', '-')}", dest=f"set_{f.name}", type=float,
                           default=None, metavar="X")


def _overrides(args: argparse.Namespace, cls: type, skip: tuple[str, ...] = ()) -> dict[str, Any]:
    return {f.name: getattr(args, f"set_{f.name}") for f in dataclasses.fields(cls)
            if f.name not in skip and getattr(args, f"set_{f.name}", None) is not None}


def _run_optical(args: argparse.Namespace) -> dict[str, float]:
    params = load_optical(args.preset, **_overrides(args, OpticalParams, ("ber",)))
    return optical_budget(params, args.bitrate, args.pointing_error_deg, args.set_ber)


def _run_rf(args: argparse.Namespace) -> dict[str, float]:
    params = load_rf(args.preset, **_overrides(args, RfParams))
    return rf_budget(params, args.distance, args.g_tx_db, args.g_rx_db)


def add_link_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``link {optical,rf}`` to a CLI; each leaf sets ``func(args) -> dict``."""
    link = subparsers.add_parser("link", help="optical / RF link budget, printed as JSON")
    kinds = link.add_subparsers(dest="link_kind", required=True)
    opt = kinds.add_parser("optical", help="range and connectivity cone, (4.10)-(4.11)")
    opt.add_argument("--bitrate", type=float, required=True, help="bit rate B, bit/s")
    opt.add_argument("--pointing-error-deg", type=float, default=0.0, help="phi_max, deg")
    opt.add_argument("--preset", default="optical_table_4_1", help="preset name or TOML path")
    _add_overrides(opt, OpticalParams)
    opt.set_defaults(func=_run_optical)
    rf = kinds.add_parser("rf", help="received signal strength, (4.35)-(4.36)")
    rf.add_argument("--distance", type=float, required=True, help="Tx-Rx distance, m")
    rf.add_argument("--g-tx-db", type=float, default=0.0, help="transmit antenna gain, dBi")
    rf.add_argument("--g-rx-db", type=float, default=0.0, help="receive antenna gain, dBi")
    rf.add_argument("--preset", default="rf_table_4_3", help="preset name or TOML path")
    _add_overrides(rf, RfParams)
    rf.set_defaults(func=_run_rf)
    return link


# physical ranges of the command's own inputs: option -> (lower, upper, open at lower, open at upper)
_RANGES = {
    "bitrate": (0.0, math.inf, True, True),
    "pointing_error_deg": (0.0, 90.0, False, True),
    "distance": (0.0, math.inf, True, True),
    "set_ber": (0.0, 0.5, True, True),  # as OpticalParams.ber: above 0.5 a guess does better
    "g_tx_db": (-math.inf, math.inf, True, True),
    "g_rx_db": (-math.inf, math.inf, True, True),
}


def check_inputs(args: argparse.Namespace) -> None:
    """Refuse non-physical inputs (ValueError naming the option): NaN or infinite values,
    a bit rate or distance <= 0, a pointing error outside [0, 90) deg, a BER outside (0, 0.5).
    Preset overrides are checked by the preset's own declared ranges."""
    for name, value in sorted(vars(args).items()):  # every preset override: a finite number
        if name.startswith("set_") and isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"--{name.removeprefix('set_').replace('_', '-')}: must be a finite number, got {value}")
    for name, (low, high, open_low, open_high) in _RANGES.items():
        value = getattr(args, name, None)
        if value is None:
            continue
        option = "--" + name.removeprefix("set_").replace("_", "-")
        if not math.isfinite(value):
            raise ValueError(f"{option}: must be a finite number, got {value}")
        if (value <= low if open_low else value < low) or (value >= high if open_high else value > high):
            left, right = "(" if open_low else "[", ")" if open_high else "]"
            raise ValueError(f"{option}: must be in {left}{low:g}, {high:g}{right}, got {value:g}")


def run(args: argparse.Namespace) -> int:
    """Evaluate the parsed ``link`` command and print its JSON; exit status."""
    try:
        check_inputs(args)
        with np.errstate(all="ignore"):  # a non-finite result is refused below, in one line
            result = args.func(args)
        bad = sorted(k for k, v in result.items() if isinstance(v, float) and not math.isfinite(v))
        if bad:
            raise ValueError(f"no finite {', '.join(bad)} for these inputs (e.g. a pointing error "
                             f"beyond the field of view, or a rate the link cannot carry at any range)")
    except (ValueError, FileNotFoundError) as exc:
        print(f"skyground link: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(json.dumps(result, indent=2, sort_keys=True, allow_nan=False))
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """``python -m channel.link_budget {optical,rf} ...``."""
    parser = argparse.ArgumentParser(prog="python -m channel.link_budget")
    sub = parser.add_subparsers(dest="command", required=True)
    add_link_parser(sub)
    return run(parser.parse_args(["link", *(sys.argv[1:] if argv is None else argv)]))


if __name__ == "__main__":
    raise SystemExit(main())
