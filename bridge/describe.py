"""``skyground run SCENARIO --describe``: every participant's parameters, for a user."""

from __future__ import annotations

import dataclasses

from bridge.modules import load_participant_module
from bridge.params import describe, params_class
from bridge.scenario import Scenario, check_parameters


_PER_ELEMENT = object()  # a field of the tables of an array: no single value to show


def _value_at(params, path: str):
    value = params
    for part in path.split("."):
        if isinstance(value, tuple):
            return _PER_ELEMENT
        if value is None or not dataclasses.is_dataclass(value):
            return None
        value = getattr(value, part)
    return value


def describe_scenario(scenario: Scenario) -> str:
    """A table per participant: parameter, value in this scenario, unit, default, range, meaning."""
    parsed = check_parameters(scenario)
    lines = [f"scenario {scenario.name} ({scenario.source}): seed {scenario.seed}, step {scenario.step_s:g} s, "
             f"duration {scenario.duration_s:g} s"]
    for spec in scenario.participants:
        module = load_participant_module(spec.module, spec.module_dir)
        rows = describe(params_class(module))
        lines.append("")
        lines.append(f"[{spec.name}] {spec.module}" + ("" if rows else ": no parameters"))
        for row in rows:
            value = _value_at(parsed[spec.name], row.path)
            unit = f" {row.unit}" if row.unit else ""
            if value is _PER_ELEMENT:  # a field of each table of an array
                head = f"{row.path} (each element,{unit or ' no unit'})"
            else:
                shown = "" if dataclasses.is_dataclass(value) else repr(value)
                head = f"{row.path} = {shown}{unit}"
            extra = "; ".join(x for x in (row.allowed, row.symbol) if x)
            lines.append(f"  {head}   (default {row.default}{'; ' + extra if extra else ''})"
                         f"{'  ' + row.doc if row.doc else ''}")
    return "\n".join(lines)
