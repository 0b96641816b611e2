"""Records: the one declaration of a CSV file's columns, units and meanings.

A record is a frozen dataclass decorated with :func:`record` whose fields are declared with
:func:`column`. The rule for names: **the column name is the field name**, and a name that ends
in a unit suffix of :data:`UNIT_SUFFIXES` (``x_m``, ``t_s``, ``pair_rss_dbw``) must declare
that unit, and a column of one of those units must end in its suffix: :func:`record`
refuses a class that breaks either, so a header never disagrees with its units. Other
columns (counts, flags, ``eps_xy``) carry their unit in the declaration only. The writer (:class:`bridge.timeseries.TimeSeriesWriter`)
takes the record class for its header; ``python -m bridge.records_doc`` writes the column
tables of docs/outputs.md from the same declarations.

Example
-------
>>> @record
... class Sample:
...     t_s: float = column("sim time", unit="s")
...     x_m: float = column("position", unit="m", frame="ENU")
>>> column_names(Sample)
('t_s', 'x_m')
"""

from __future__ import annotations

import dataclasses
import operator
from collections.abc import Callable
from typing import Any

UNIT_SUFFIXES = {
    "s": "s", "us": "µs", "m": "m", "mps": "m/s", "mps2": "m/s²", "rad": "rad", "radps": "rad/s",
    "n": "N", "kg": "kg", "db": "dB", "dbw": "dBW", "dbm": "dBm", "bps": "bit/s", "bytes": "B",
}
"""Column name suffix -> the unit it names (docs/outputs.md, "Files")."""
_SUFFIX_OF_UNIT = {unit: suffix for suffix, unit in UNIT_SUFFIXES.items()}

_META = "skyground.record"


@dataclasses.dataclass(frozen=True)
class Column:
    """One declared column: its name (the field's), unit, frame and one-line meaning."""

    name: str
    unit: str
    frame: str
    meaning: str


def column(meaning: str, unit: str = "", frame: str = "") -> Any:
    """A record field: its one-line ``meaning``, ``unit`` (``""``: none) and ``frame``."""
    return dataclasses.field(metadata={_META: (unit, frame, meaning)})


def _suffix(name: str) -> str:
    """The unit suffix ``name`` ends with (its last ``_`` part, if one of :data:`UNIT_SUFFIXES`),
    or ``""``."""
    stem, sep, suffix = name.rpartition("_")
    return suffix if sep and stem and suffix in UNIT_SUFFIXES else ""


def _check_unit(cls_name: str, name: str, unit: str) -> None:
    """Refuse a field whose name's unit suffix names another unit than the one it declares,
    or that declares a unit with a suffix and does not end in it."""
    suffix = _suffix(name)
    if suffix and UNIT_SUFFIXES[suffix] != unit:
        raise TypeError(f"{cls_name}.{name}: the suffix _{suffix} names {UNIT_SUFFIXES[suffix]!r}, "
                        f"the field declares {unit!r}")
    if not suffix and unit in _SUFFIX_OF_UNIT:
        raise TypeError(f"{cls_name}.{name}: declares {unit!r}, so its name must end in _{_SUFFIX_OF_UNIT[unit]}")


def record(cls: type) -> type:
    """Make ``cls`` a frozen record dataclass and check its fields (see the module docstring)."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    if not dataclasses.fields(cls):
        raise TypeError(f"{cls.__name__}: a record needs at least one column")
    declared = []
    for f in dataclasses.fields(cls):
        if _META not in f.metadata:
            raise TypeError(f"{cls.__name__}.{f.name}: declare it with bridge.records.column()")
        unit, frame, meaning = f.metadata[_META]
        _check_unit(cls.__name__, f.name, unit)
        declared.append(Column(f.name, unit, frame, meaning))
    cls.__record_columns__ = tuple(declared)
    cls.__record_values__ = operator.attrgetter(*(c.name for c in declared))
    return cls


def is_record(cls: object) -> bool:
    """Whether ``cls`` was declared with :func:`record`."""
    return isinstance(cls, type) and "__record_columns__" in vars(cls)


def columns(cls: type) -> tuple[Column, ...]:
    """The declared columns of a record class, in field order."""
    if not is_record(cls):
        raise TypeError(f"{cls!r} is not a bridge.records.record class")
    return cls.__record_columns__


def column_names(cls: type) -> tuple[str, ...]:
    """The CSV header of a record class."""
    return tuple(c.name for c in columns(cls))


def row_getter(cls: type) -> Callable[[Any], tuple]:
    """A function from a record instance to its values in column order (a CSV row)."""
    getter = cls.__record_values__
    if len(columns(cls)) == 1:  # attrgetter of one name returns the bare value
        return lambda instance: (getter(instance),)
    return getter


def record_dict(instance: Any) -> dict[str, Any]:
    """A record's columns as ``name -> value`` in column order: what ``dataclasses.asdict``
    gives for a record (whose columns are plain values), without its deep copy of each value."""
    cls = type(instance)
    return dict(zip(column_names(cls), row_getter(cls)(instance), strict=True))
