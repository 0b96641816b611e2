"""Where every figure of skyground is saved: one format for a run, a sweep or a plot command.

``--plot-format png|pdf|svg`` (``skyground run``, ``trials``, ``coalition sweep-*``,
``plot ...``) picks the file type of every figure the command writes; :func:`save_figure`
is the one place a figure becomes a file. The files carry no creation date or software
version, so the same run gives the same figure bytes (as its CSVs): PNG without its
``Software`` text chunk, PDF without ``CreationDate``/``Producer``/``Creator``, SVG without
its date and with a fixed id salt (docs/figures.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

PLOT_FORMATS = ("png", "pdf", "svg")
DEFAULT_PLOT_FORMAT = "png"

# matplotlib's metadata keys per backend; None leaves the key out of the file
_UNDATED = {
    "png": {"Software": None},
    "pdf": {"Creator": None, "Producer": None, "CreationDate": None},
    "svg": {"Creator": None, "Date": None},
}


def add_plot_format_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--plot-format`` (png, pdf or svg; default png) to a command's parser."""
    parser.add_argument("--plot-format", choices=PLOT_FORMATS, default=DEFAULT_PLOT_FORMAT,
                        help="file type of every figure written (default png; pdf and svg for papers)")


def figure_path(stem: Path, plot_format: str = DEFAULT_PLOT_FORMAT) -> Path:
    """``stem`` (a path without extension, e.g. ``out/lift_z``) with the format's suffix."""
    if plot_format not in PLOT_FORMATS:
        raise ValueError(f"plot format {plot_format!r}: choose one of {', '.join(PLOT_FORMATS)}")
    stem = Path(stem)
    return stem.parent / f"{stem.name}.{plot_format}"


def save_figure(fig, stem: Path, plot_format: str = DEFAULT_PLOT_FORMAT, dpi: int = 110,
                **savefig_kwargs) -> Path:
    """Save the matplotlib figure ``fig`` as ``stem.<plot_format>``, close it, return the path.

    ``dpi`` sets the raster resolution (PNG; the vector formats keep their lines exact).
    A figure made with ``matplotlib.figure.Figure`` (no pyplot) is simply released.
    """
    import matplotlib
    import matplotlib.pyplot as plt

    path = figure_path(stem, plot_format)
    with matplotlib.rc_context({"svg.hashsalt": "skyground"}):  # SVG ids: the same every run
        fig.savefig(path, format=plot_format, dpi=dpi, metadata=_UNDATED[plot_format], **savefig_kwargs)
    plt.close(fig)
    return path


def save_figure_to(fig, path: Path, dpi: int = 110) -> Path:
    """Save ``fig`` to the file ``path`` (``--out FILE``), its suffix naming the format
    (.png, .pdf or .svg); close it and return the path.

    Raises
    ------
    ValueError
        When the suffix is none of those.
    """
    path = Path(path)
    plot_format = path.suffix.lstrip(".").lower()
    if plot_format not in PLOT_FORMATS:
        raise ValueError(f"{path}: the file name must end in {', '.join('.' + f for f in PLOT_FORMATS)}")
    return save_figure(fig, path.with_suffix(""), plot_format, dpi=dpi)
