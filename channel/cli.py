"""The channel's subcommands of ``skyground``: link, plot channel, bench channel; and the
``plot`` group's ``compare`` (:mod:`bridge.plot_compare`), which is not the channel's.

:func:`register` adds them (``skyground.cli`` collects it with the other packages').
"""

from __future__ import annotations

import json
from pathlib import Path

from bridge.exit_codes import EXIT_OK
from bridge.figure_files import add_plot_format_argument
from bridge.plot_compare import add_compare_parser


def register(commands, benches) -> None:
    """Add ``link`` and ``plot`` (channel, compare) to ``commands`` and ``channel`` to ``benches`` (argparse
    sub-parser actions of ``skyground`` and ``skyground bench``)."""
    from channel import link_budget

    link = link_budget.add_link_parser(commands)
    link.set_defaults(handler=link_budget.run)
    parser = commands.add_parser("plot", help="draw model figures, or series of runs side by side")
    what = parser.add_subparsers(dest="what", required=True)
    plot = what.add_parser("channel", help="contour maps like Figs. 4.2 and 4.14")
    plot.add_argument("--out", type=Path, default=Path("runs") / "plots",
                      help="output folder (default runs/plots)")
    add_plot_format_argument(plot)
    plot.set_defaults(handler=_plot_channel)
    add_compare_parser(what)
    bench = benches.add_parser("channel", help="channel service cost per step beside a naive loop")
    bench.add_argument("--json", action="store_true", help="print JSON only")
    bench.add_argument("--counts", default="10,50,200",
                       help="radio counts of the full model, 20 m cube (counts above 200 are skipped)")
    bench.add_argument("--cutoff-counts", default="200,1000",
                       help="radio counts of the sensitivity cutoff (a field growing with the count)")
    bench.add_argument("--steps", type=int, default=30, help="steps per measurement")
    bench.set_defaults(handler=_bench_channel)


def _plot_channel(args) -> int:
    from channel import plots

    args.out.mkdir(parents=True, exist_ok=True)
    return plots.main(["--out", str(args.out), "--plot-format", args.plot_format])


def _bench_channel(args) -> int:
    from channel.bench import run_bench

    report = run_bench([int(c) for c in args.counts.split(",")], steps=args.steps,
                       cutoff_counts=[int(c) for c in args.cutoff_counts.split(",") if c])
    print(json.dumps(report, indent=2))
    return EXIT_OK
