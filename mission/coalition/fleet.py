"""A user's fleet and task as tables (TOML), turned into a :class:`Problem`.

The format (also the coalition planner's parameters, :mod:`mission.coalition.planner`)::

    [task]
    name = "relays"                                    # optional
    requires = { sensing = 8, radio = 6, lifting = 1.5 }   # w^tau (5.6), resources in this order

    [agents]
    relays-0 = { radio = 2, lifting = 0.5 }            # w^{a_i} (5.7); a resource left out is 0
    sensors-0 = { sensing = 2 }
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path

from mission.coalition.model import CoalitionInputError, Problem


def _number(where: str, value) -> float:
    try:
        number = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan
    except OverflowError:  # an integer beyond any float
        number = math.inf
    if not math.isfinite(number):
        raise CoalitionInputError(f"{where}: expected a finite number, got {value!r}")
    return number


def problem_from_tables(requires: Mapping, agents: Mapping, other_resources: str = "error") -> Problem:
    """The problem of ``requires`` (resource -> amount) and ``agents`` (name -> resource -> amount).

    ``other_resources``: ``"error"`` refuses a capability the task does not require (a typo,
    in a file written for one task); ``"ignore"`` drops it (a fleet declared once for many
    tasks, as the planner's scenario tables are).
    """
    if not isinstance(requires, Mapping) or not requires:
        raise CoalitionInputError("task.requires: expected a non-empty table resource = amount")
    if not isinstance(agents, Mapping) or not agents:
        raise CoalitionInputError("agents: expected a non-empty table name = { resource = amount, ... }")
    resources = tuple(str(r) for r in requires)
    w = [_number(f"task.requires.{r}", requires[r]) for r in resources]
    rows = []
    for name, table in agents.items():
        if not isinstance(table, Mapping):
            raise CoalitionInputError(f"agents.{name}: expected a table resource = amount, got {table!r}")
        unknown = [r for r in table if r not in requires]
        if unknown and other_resources == "error":
            raise CoalitionInputError(
                f"agents.{name}.{unknown[0]}: not a resource of the task (resources: {', '.join(resources)})")
        rows.append([_number(f"agents.{name}.{r}", table.get(r, 0.0)) for r in resources])
    return Problem(w, rows, agents=tuple(str(a) for a in agents), resources=resources)


def load(path: Path) -> tuple[str, Problem]:
    """The task name and problem of a TOML file (one-line :class:`CoalitionInputError` on any fault)."""
    try:
        data = tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise CoalitionInputError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CoalitionInputError(f"{path}: cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise CoalitionInputError(f"{path}: not valid TOML: {exc}") from None
    unknown = sorted(set(data) - {"task", "agents"})
    if unknown:
        raise CoalitionInputError(f"{path}: unknown table {unknown[0]!r} (expected [task] and [agents])")
    task = data.get("task")
    if not isinstance(task, Mapping):
        raise CoalitionInputError(f"{path}: missing [task] with requires = {{ resource = amount, ... }}")
    extra = sorted(set(task) - {"name", "requires"})
    if extra:
        raise CoalitionInputError(f"{path}: task.{extra[0]}: unknown key (expected name, requires)")
    name = task.get("name", Path(path).stem)
    if not isinstance(name, str) or not name.strip():
        raise CoalitionInputError(f"{path}: task.name: expected a non-empty string, got {name!r}")
    try:
        problem = problem_from_tables(task.get("requires"), data.get("agents"))
    except CoalitionInputError as exc:
        raise CoalitionInputError(f"{path}: {exc}") from None
    return name, problem
