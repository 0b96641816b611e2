"""The column tables of docs/outputs.md, written from the record classes (bridge.records).

Each table sits between two markers naming its record class::

    <!-- columns: vehicles.records.QuadrotorRecord -->
    | column | unit | frame | meaning |
    ...
    <!-- /columns -->

``python -m bridge.records_doc docs/outputs.md`` rewrites every such table from its class;
``--check`` only reports the tables that differ (exit 1), as tests/test_outputs_doc.py does.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path

from bridge.records import columns

BLOCK = re.compile(r"(<!-- columns: (?P<name>[\w.]+) -->\n)(?P<body>.*?)(<!-- /columns -->)", re.DOTALL)


def record_class(dotted: str) -> type:
    """The record class of a ``module.Class`` name."""
    module, _, name = dotted.rpartition(".")
    return getattr(importlib.import_module(module), name)


def table(record: type) -> str:
    """The Markdown table of a record class's columns, one row per column in file order."""
    lines = ["| column | unit | frame | meaning |", "|---|---|---|---|"]
    for c in columns(record):
        lines.append(f"| `{c.name}` | {c.unit} | {c.frame} | {c.meaning} |")
    return "\n".join(lines) + "\n"


def render(text: str) -> str:
    """``text`` with every marked table rewritten from its record class."""
    return BLOCK.sub(lambda m: m.group(1) + table(record_class(m.group("name"))) + m.group(4), text)


def documented(text: str) -> list[str]:
    """The record classes ``text`` has a marked table of, in order."""
    return [m.group("name") for m in BLOCK.finditer(text)]


def stale(text: str) -> list[str]:
    """The record classes whose marked table in ``text`` differs from its declaration."""
    return [m.group("name") for m in BLOCK.finditer(text)
            if m.group("body") != table(record_class(m.group("name")))]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bridge.records_doc", description=__doc__.splitlines()[0])
    parser.add_argument("doc", type=Path, help="Markdown file with marked column tables (docs/outputs.md)")
    parser.add_argument("--check", action="store_true", help="report stale tables, exit 1 if any; write nothing")
    args = parser.parse_args(argv)
    try:
        text = args.doc.read_text(encoding="utf-8")
    except OSError as exc:
        print(f"cannot read {args.doc}: {exc.strerror}", file=sys.stderr)
        return 2
    try:
        differ = stale(text)
    except (ImportError, AttributeError, TypeError) as exc:  # a marker naming no record class
        print(f"{args.doc}: a columns marker names no record class: {exc}", file=sys.stderr)
        return 2
    if args.check:
        for name in differ:
            print(f"{args.doc}: the table of {name} differs from its record class", file=sys.stderr)
        return 1 if differ else 0
    args.doc.write_text(render(text), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
