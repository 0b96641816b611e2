"""``skyground plot compare RUN_A RUN_B [RUN ...] [--series CSV:COLUMN ...] [--out FILE]``.

Draws chosen time series of two or more run folders on one sim-time axis (every CSV's
``t_s`` column), one panel per series, one line per run, the legend naming the runs. Without
``--series`` it takes the first of :data:`DEFAULT_SERIES` that every run has (the mission's
headline series), else the first column of the first CSV they share. A run folder, CSV or
column that is not there ends the command with one line (exit 2), a column with the
closest names (difflib). See docs/figures.md.
"""

from __future__ import annotations

import csv
import difflib
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridge.exit_codes import EXIT_BAD_INPUT, EXIT_OK
from bridge.figure_files import DEFAULT_PLOT_FORMAT, PLOT_FORMATS, add_plot_format_argument

TIME_COLUMN = "t_s"  # sim time in every CSV of a run (docs/outputs.md)
# the missions' headline series, most specific first: connectivity c of several relays,
# of one relay, the optical downlink, the data mule's optical strength, a vehicle's height
DEFAULT_SERIES = ("team.csv:c", "monitor.csv:c", "track_optical.csv:down_bps", "datamule.csv:o_dbm",
                  "quad1.csv:z_m", "mule.csv:z_m", "tx.csv:z_m")
DEFAULT_OUT = Path("runs") / "plots"


class CompareError(ValueError):
    """Bad input to ``plot compare``: the one line the command prints."""


@dataclass(frozen=True)
class Series:
    """One CSV column of the runs: ``file`` (e.g. ``quad1.csv``) and ``column`` (``z_m``)."""

    file: str
    column: str

    @classmethod
    def parse(cls, text: str) -> Series:
        file, sep, column = text.partition(":")
        if not sep or not file or not column:
            raise CompareError(f"--series {text}: write it as CSV:COLUMN, e.g. quad1.csv:z_m")
        return cls(file if file.endswith(".csv") else f"{file}.csv", column)

    def __str__(self) -> str:
        return f"{self.file}:{self.column}"


def read_column(run: Path, series: Series) -> tuple[np.ndarray, np.ndarray]:
    """(sim time t_s, values) of ``series`` in the run folder ``run``; empty cells are NaN.

    Raises
    ------
    CompareError
        The CSV or the column is not there (with the closest column names), or has no t_s.
    """
    path = run / series.file
    if not path.is_file():
        present = sorted(p.name for p in run.glob("*.csv"))
        raise CompareError(f"{run}: no {series.file} (its CSVs: {', '.join(present) or 'none'})")
    with path.open(newline="") as stream:
        rows = csv.reader(stream)
        header = next(rows, [])
        table = list(rows)
    for wanted in (TIME_COLUMN, series.column):
        if wanted not in header:
            close = difflib.get_close_matches(wanted, header, n=3)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
            what = "no sim-time column" if wanted == TIME_COLUMN else "no column"
            raise CompareError(f"{path}: {what} {wanted!r}{hint}")
    t, v = header.index(TIME_COLUMN), header.index(series.column)

    def number(cell: str) -> float:
        try:
            return float(cell)
        except ValueError:  # empty cell, or a word (e.g. a mode's name): not drawn
            return np.nan

    return (np.array([number(r[t]) for r in table if len(r) > v]),
            np.array([number(r[v]) for r in table if len(r) > v]))


def default_series(runs: list[Path]) -> Series:
    """The first of :data:`DEFAULT_SERIES` every run has, else the first column after
    t_s of the first CSV (by name) they all have."""
    for text in DEFAULT_SERIES:
        series = Series.parse(text)
        if all(_has_column(run / series.file, series.column) for run in runs):
            return series
    shared = sorted(set.intersection(*({p.name for p in run.glob("*.csv")} for run in runs)))
    for name in shared:
        with (runs[0] / name).open(newline="") as stream:
            header = next(csv.reader(stream), [])
        if TIME_COLUMN in header and len(header) > 1:
            return Series(name, next(c for c in header if c != TIME_COLUMN))
    raise CompareError(f"the runs share no CSV with a {TIME_COLUMN} column; name one with --series CSV:COLUMN")


def _has_column(path: Path, column: str) -> bool:
    if not path.is_file():
        return False
    with path.open(newline="") as stream:
        header = next(csv.reader(stream), [])
    return TIME_COLUMN in header and column in header


def run_labels(runs: list[Path]) -> list[str]:
    """Each run's legend name: its folder name, or the path where two names are alike."""
    names = [run.resolve().name for run in runs]
    return names if len(set(names)) == len(names) else [str(run) for run in runs]


def compare(runs: list[Path], series: list[Series], out: Path) -> Path:
    """Draw ``series`` of ``runs`` into the file ``out`` (.png, .pdf or .svg); return it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bridge.figure_files import save_figure_to

    missing = [run for run in runs if not run.is_dir()]
    if missing:
        raise CompareError(f"{missing[0]}: no such run folder")
    if len(runs) < 2:
        raise CompareError("name two or more run folders to compare")
    series = series or [default_series(runs)]
    data = [[read_column(run, s) for run in runs] for s in series]  # every error before drawing
    labels = run_labels(runs)
    fig, axes = plt.subplots(len(series), 1, figsize=(8, 2.6 * len(series) + 1.0), sharex=True,
                             squeeze=False, layout="constrained")
    for ax, s, columns in zip(axes[:, 0], series, data):
        for label, (t, values), style in zip(labels, columns, _styles()):
            ax.plot(t, values, style, lw=1.2, label=label)
        ax.set_ylabel(f"{s.column}\n({s.file})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=9, loc="best")
    axes[-1, 0].set_xlabel("sim time t (s)")
    fig.suptitle(f"{len(runs)} runs: {', '.join(str(s) for s in series)}")
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_figure_to(fig, out)


def _styles():
    """Line styles that stay apart in print (grey scale) as well as in colour."""
    while True:
        yield from ("-", "--", "-.", ":")


def add_compare_parser(plots) -> None:
    """Add ``compare`` to the sub-parser action of ``skyground plot``."""
    parser = plots.add_parser("compare", help="series of two or more runs on one sim-time axis",
                              description="Draw chosen CSV series of two or more run folders on one "
                              "sim-time axis, one panel per series, one line per run (docs/figures.md).")
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN", help="run folders (two or more)")
    parser.add_argument("--series", action="append", default=[], metavar="CSV:COLUMN",
                        help="a CSV column to draw, e.g. quad1.csv:z_m (repeatable; default: the "
                        "mission's headline series)")
    parser.add_argument("--out", type=Path, metavar="FILE", help="figure file; .png, .pdf or .svg "
                        f"(default {DEFAULT_OUT}/compare.<--plot-format>)")
    add_plot_format_argument(parser)
    parser.set_defaults(handler=_compare)


def _compare(args) -> int:
    out = args.out or DEFAULT_OUT / f"compare.{args.plot_format or DEFAULT_PLOT_FORMAT}"
    try:
        if out.suffix.lstrip(".").lower() not in PLOT_FORMATS:
            raise CompareError(f"--out {out}: the file name must end in "
                               f"{', '.join('.' + f for f in PLOT_FORMATS)}")
        path = compare(list(args.runs), [Series.parse(s) for s in args.series], out)
    except CompareError as exc:
        print(f"skyground plot compare: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(path)
    return EXIT_OK
