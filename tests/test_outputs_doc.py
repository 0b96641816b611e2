"""docs/outputs.md's column tables against the record classes that declare the CSVs."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from bridge.records import column, column_names, is_record, record, record_dict
from bridge.records_doc import documented, main, record_class, stale
from bridge.timeseries import TimeSeriesWriter

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "outputs.md"
PACKAGES = ("bridge", "vehicles", "channel", "mission")


def _declared_records() -> list[str]:
    """``module.Class`` of every class decorated with ``@record`` in the packages (ast scan)."""
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            source = path.read_text(encoding="utf-8")
            if "@record" not in source:  # the parse below is what the scan trusts; this only skips
                continue
            module = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            for node in ast.parse(source).body:
                if isinstance(node, ast.ClassDef) and any(
                        isinstance(d, ast.Name) and d.id == "record" for d in node.decorator_list):
                    found.append(f"{module}.{node.name}")
    return found


def test_every_record_class_has_a_table_and_every_table_a_record_class():
    declared, tables = _declared_records(), documented(DOC.read_text(encoding="utf-8"))
    assert len(declared) >= 12  # vehicles 3, lift 1, channel 3, data mule 3, relays 2: the scan finds them
    assert sorted(set(declared) - set(tables)) == [], "record classes without a table in docs/outputs.md"
    assert sorted(set(tables) - set(declared)) == [], "tables in docs/outputs.md of no record class"
    assert len(tables) == len(set(tables)), "a record class documented twice"
    assert all(is_record(record_class(name)) for name in tables)


def test_committed_tables_match_their_record_classes():
    assert stale(DOC.read_text(encoding="utf-8")) == [], "run python -m bridge.records_doc docs/outputs.md"


def test_check_finds_a_stale_table_and_a_bad_marker(tmp_path, capsys):
    doc = tmp_path / "outputs.md"
    text = DOC.read_text(encoding="utf-8")
    doc.write_text(text.replace("| `tension_n` | N |", "| `tension_n` | kN |", 1), encoding="utf-8")
    assert main([str(doc), "--check"]) == 1
    assert "vehicles.records.QuadrotorRecord" in capsys.readouterr().err
    assert main([str(doc)]) == 0 and doc.read_text(encoding="utf-8") == text  # rewritten from the class
    doc.write_text("<!-- columns: vehicles.records.NoSuchRecord -->\n<!-- /columns -->\n", encoding="utf-8")
    assert main([str(doc), "--check"]) == 2
    assert "NoSuchRecord" in capsys.readouterr().err


def test_a_suffix_that_disagrees_with_the_unit_is_refused():
    with pytest.raises(TypeError, match="x_m"):
        @record
        class Wrong:
            x_m: float = column("position", unit="s")
    with pytest.raises(TypeError, match=r"omega_rad_s: the suffix _s names 's'"):
        @record
        class OldName:  # the names these columns once had: one suffix per name, the last _ part
            omega_rad_s: float = column("turn rate", unit="rad/s")
    with pytest.raises(TypeError, match=r"u_x: declares 'm/s²', so its name must end in _mps2"):
        @record
        class NoSuffix:
            u_x: float = column("commanded acceleration", unit="m/s²")
    with pytest.raises(TypeError, match=r"bytes_delivered: declares 'B', so its name must end in _bytes"):
        @record
        class BytesFirst:
            bytes_delivered: int = column("bytes", unit="B")
    with pytest.raises(TypeError, match="column"):
        @record
        class Undeclared:
            t_s: float = 0.0


def test_writer_takes_header_and_rows_from_the_record(tmp_path):
    @record
    class Sample:
        t_s: float = column("time", unit="s")
        armed: bool = column("armed", unit="1/0")
        omega_radps: float = column("turn rate", unit="rad/s")

    assert column_names(Sample) == ("t_s", "armed", "omega_radps")
    path = tmp_path / "s.csv"
    with TimeSeriesWriter(path, Sample) as series:
        series.write_record(Sample(0.1, True, -0.0))
        series.write((0.2, False, 1e-300))
        with pytest.raises(TypeError, match="tuple"):
            series.write_record((0.3, True, 0.0))
    assert path.read_text() == "t_s,armed,omega_radps\n0.1,1,-0.0\n0.2,0,1e-300\n"


def test_record_dict_is_the_records_columns_as_dataclasses_asdict_gives_them():
    @record
    class Sample:
        t_s: float = column("sim time", unit="s")
        count: int = column("a count")
        active: bool = column("a flag", unit="1/0")

    sample = Sample(0.25, 3, True)
    assert record_dict(sample) == dataclasses.asdict(sample) == {"t_s": 0.25, "count": 3, "active": True}
    assert list(record_dict(sample)) == list(column_names(Sample))


def test_writer_cells_are_the_same_whether_or_not_a_row_needs_converting(tmp_path):
    """Rows of floats, ints and strings go to csv as they are; a bool, None or numpy scalar
    anywhere in a row converts every cell: both give each value's own text (a numpy float
    its number, not numpy 2's ``np.float64(...)`` repr)."""
    path = tmp_path / "cells.csv"
    with TimeSeriesWriter(path, ["a", "b", "c", "d"]) as series:
        series.write((0.1, -1, "x,y", float("nan")))           # as they are
        series.write((0.1, -1, "x,y", True))                   # converted
        series.write((np.float64(0.25), np.int64(3), None, 1e16))
    assert path.read_text().splitlines()[1:] == [
        '0.1,-1,"x,y",nan', '0.1,-1,"x,y",1', "0.25,3,None,1e+16"]
