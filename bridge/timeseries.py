"""CSV time series written by participants: deterministic text, readable while running.

Floats are written with ``repr`` (shortest round-trip form), so the same run gives the
same bytes; the file is flushed every ``flush_every`` rows so a crashed run leaves at
worst a partial last line.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path


def _cell(value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value)
    return str(value)


class TimeSeriesWriter:
    """Append rows of ``columns`` to a CSV file.

    Parameters
    ----------
    path : Path
        File to (over)write.
    columns : sequence of str
        Header, with units in the names (``t_s``, ``x_m``...).
    """

    def __init__(self, path: Path, columns: Sequence[str], flush_every: int = 100) -> None:
        self.columns = list(columns)
        self._file = open(path, "w", newline="")  # noqa: SIM115 - closed in close()
        self._writer = csv.writer(self._file, lineterminator="\n")
        self._writer.writerow(self.columns)
        self._flush_every = flush_every
        self._rows = 0

    def write(self, row: Sequence) -> None:
        if len(row) != len(self.columns):
            raise ValueError(f"row of {len(row)} values for {len(self.columns)} columns")
        self._writer.writerow([_cell(v) for v in row])
        self._rows += 1
        if self._rows % self._flush_every == 0:
            self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> TimeSeriesWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
