"""CSV time series written by participants: deterministic text, readable while running.

Floats are written with ``repr`` (shortest round-trip form), booleans as 1 and 0, so the
same run gives the same bytes; the file is flushed every ``flush_every`` rows so a crashed run leaves at
worst a partial last line. The header comes from a record class (bridge.records: the one
declaration of the columns, their units and meanings) or, for files whose columns depend
on the scenario (one per body, per FMU output), from a list of names.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

from bridge.records import column_names, is_record, row_getter


_PLAIN_CELLS = frozenset((float, int, str))
"""Cell types the csv module writes as :func:`_cell` would (float ``repr``, int and str as
they are): a row of only these goes to it as it is, without a Python call per cell."""


def _cell(value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):  # numpy's floats too: their number, not numpy 2's np.float64(...)
        return repr(float(value))
    return str(value)


class TimeSeriesWriter:
    """Append rows of ``columns`` to a CSV file.

    Parameters
    ----------
    path : Path
        File to (over)write.
    columns : record class or sequence of str
        A :func:`bridge.records.record` class (its fields are the header) or the header
        itself, with units in the names (``t_s``, ``x_m``...).
    flush_every : int
        Rows between flushes.

    Rows are written with :meth:`write_record` (a record instance) or :meth:`write` (the
    values in column order, for loops that run every step).
    """

    def __init__(self, path: Path, columns: type | Sequence[str], flush_every: int = 100) -> None:
        self.record = columns if is_record(columns) else None
        self._values = row_getter(columns) if self.record else None
        self.columns = list(column_names(columns) if self.record else columns)
        self._file = open(path, "w", newline="")  # noqa: SIM115 - closed in close()
        self._writer = csv.writer(self._file, lineterminator="\n")
        self._writer.writerow(self.columns)
        self._flush_every = flush_every
        self._rows = 0

    def write(self, row: Sequence) -> None:
        if len(row) != len(self.columns):
            raise ValueError(f"row of {len(row)} values for {len(self.columns)} columns")
        if _PLAIN_CELLS.issuperset(map(type, row)):
            self._writer.writerow(row)
        else:  # bools, None, numpy scalars (csv would write True, '', the float of a float64)
            self._writer.writerow([_cell(v) for v in row])
        self._rows += 1
        if self._rows % self._flush_every == 0:
            self._file.flush()

    def write_record(self, row) -> None:
        """Write one instance of the writer's record class."""
        if type(row) is not self.record:
            raise TypeError(f"{type(row).__name__} written to a {getattr(self.record, '__name__', 'plain')} series")
        self.write(self._values(row))

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> TimeSeriesWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
