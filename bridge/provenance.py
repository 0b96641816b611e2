"""A run folder's ``scenario.toml``: the scenario as it ran, rerunnable as is.

The resolved scenario (``--set`` overrides, ``--seed``, ``--rtf``, ``--duration`` and
``--external`` applied, every top-level and ``[bus]`` field written out even where it
took its default) is written before the run starts, so
``skyground run runs/<x>/scenario.toml`` runs the same scenario with the same seed and
gives the same bytes. Floats are written with ``repr`` (shortest round trip), so the
values read back are the values that ran.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from bridge.scenario import Scenario

SCENARIO_FILE = "scenario.toml"


def _key(key: str) -> str:
    if key and all(c.isalnum() or c in "_-" for c in key):
        return key
    return json.dumps(key)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string: JSON's escapes are TOML's
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {value!r} ({type(value).__name__}) to TOML")


def scenario_toml(scenario: Scenario) -> str:
    """The TOML text of ``scenario`` (see the module docstring)."""
    lines = [
        # no source path here: the file's bytes must not depend on where skyground is installed
        "# the resolved scenario of this run; `skyground run` this file to rerun it",
        f"name = {_value(scenario.name)}",
        f"description = {_value(scenario.description)}",
        f"seed = {_value(scenario.seed)}",
        f"step_s = {_value(scenario.step_s)}",
        f"duration_s = {_value(scenario.duration_s)}",
        f"rtf = {_value(scenario.rtf)}",
        "",
        "[bus]",
        f"timeout_s = {_value(scenario.timeout_s)}",
        f"join_timeout_s = {_value(scenario.join_timeout_s)}",
        f"barrier = {_value(scenario.barrier)}",
    ]
    if scenario.tls_dir:  # the certificates' folder, absolute: the rerun stays a secure run
        lines += ["", "[bus.security]", f"tls = {_value(str(Path(scenario.tls_dir).resolve()))}"]
    for spec in scenario.participants:
        lines += ["", "[[participants]]", f"name = {_value(spec.name)}", f"module = {_value(spec.module)}"]
        if spec.module_dir:  # where the check found it, absolute: the rerun imports the same file
            lines.append(f"module_dir = {_value(spec.module_dir)}")
        lines += [f"external = {_value(spec.external)}", "[participants.params]"]
        lines += [f"{_key(k)} = {_value(v)}" for k, v in spec.params.items()]
    return "\n".join(lines) + "\n"


def write_scenario(out_dir: Path, scenario: Scenario) -> None:
    """Write ``<out_dir>/scenario.toml``."""
    (out_dir / SCENARIO_FILE).write_text(scenario_toml(scenario))
