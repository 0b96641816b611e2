"""Scenario files: which participants take part in a run, with what parameters.

A scenario is a TOML file::

    name = "pingpong"          # optional, defaults to the file name
    description = "..."
    seed = 1
    step_s = 0.01              # bus step
    duration_s = 10.0          # inf: run until stopped
    rtf = 0.0                  # 0: as fast as possible; 1: real time

    [bus]
    timeout_s = 10.0           # a participant silent this long ends the run
    join_timeout_s = 30.0
    barrier = "auto"           # "tick": every step waits for the coordinator's tick;
                               # "auto": the one-hop barrier where it can work (docs/bus.md)

    [bus.security]
    tls = "certs"              # TLS with mutual authentication and access control, with
                               # the certificates of this folder (relative to the file;
                               # docs/multihost.md); `skyground run --tls DIR` does the same

    [[participants]]
    name = "ping1"
    module = "mission.pingpong"   # must define create(context): a dotted name or a .py file
                                  # (where each is looked for: bridge.modules)
    module_dir = ""               # optional: the folder to import it from
    external = false              # true: started by hand, e.g. on another host
    [participants.params]
    rate = 3

Every mistake (unknown key, wrong type, unknown module, a parameter the participant does
not declare or an out-of-range value, a reference to a vehicle that is not there, a bus
step a participant's rates cannot divide) is reported as one :class:`ScenarioError` naming
the file, the TOML path and the nearest valid key, before anything runs. Every number is
bounded: non-finite values are refused (``duration_s = inf`` runs until stopped), and the
bounds and their reasons are in docs/sdk.md (Parameters).

A participant whose ``Params`` class names a field in ``scenario_field`` (a class variable;
the coalition planner's ``others``) is given, in that field, every other participant's
``module`` and ``params`` as the scenario holds them after ``--set`` overrides
(:func:`share_scenario`): it reads the vehicles' and the channel's own parameters instead
of a copy. A value written in the file for that field is replaced.
"""

from __future__ import annotations

import difflib
import importlib.resources
import math
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from bridge import application, modules
from bridge.barrier import AUTO, SCENARIO_CHOICES
from bridge.params import ParamError, check_references, nearest, params_class, parse_params

NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")
# Bounds on the run's numbers; the reasons are in docs/sdk.md (Parameters).
MAX_SEED = 2**63 - 1  # TOML's integers are 64-bit signed: the run folder's scenario.toml reads back
MAX_STEP_S = 60.0  # a bus step is one exchange of messages; vehicles integrate inside it
MAX_DURATION_S = 1e9  # ~32 years: far inside 2**53 us, where float seconds stop counting whole us
MAX_TIMEOUT_S = 86400.0  # one day: a longer wait is no hang detection at all


class ScenarioError(ValueError):
    """A scenario that cannot be run, with the file and field at fault."""


@dataclass(frozen=True)
class ParticipantSpec:
    """One participant of a scenario.

    Attributes
    ----------
    name : str
        Unique name; also its key chunk and the stem of its output files.
    module : str
        The module defining ``create(context)``: a dotted name or a ``.py`` file
        (:mod:`bridge.modules`).
    params : dict
        Its parameters as written; checked against the module's declared ``Params``.
    external : bool
        Started outside the launcher (another host); the launcher only waits for it.
    module_dir : str
        The absolute folder ``module`` was found in (:func:`bridge.modules.locate`);
        ``""`` when it is importable as is.
    """

    name: str
    module: str
    params: dict = field(default_factory=dict)
    external: bool = False
    module_dir: str = ""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for the file format)."""

    name: str
    source: str
    seed: int = 0
    step_s: float = 0.01
    duration_s: float = 10.0
    rtf: float = 0.0
    timeout_s: float = 10.0
    join_timeout_s: float = 30.0
    barrier: str = AUTO  # bus.barrier, one of bridge.barrier.SCENARIO_CHOICES
    tls_dir: str = ""  # bus.security.tls, resolved against the scenario's folder; "": plain TCP
    description: str = ""
    participants: tuple[ParticipantSpec, ...] = ()

    @property
    def step_us(self) -> int:
        return round(self.step_s * 1e6)

    @property
    def steps(self) -> int | None:
        """Number of steps to run, or None to run until stopped."""
        if math.isinf(self.duration_s):
            return None
        return round(self.duration_s / self.step_s)

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "seed": self.seed,
            "step_s": self.step_s,
            "duration_s": self.duration_s,
            "participants": [
                {"name": p.name, "module": p.module, "params": p.params, "external": p.external}
                for p in self.participants
            ],
        }


_TOP = {
    "name": str,
    "description": str,
    "seed": int,
    "step_s": float,
    "duration_s": float,
    "rtf": float,
    "bus": dict,
    "participants": list,
}
_BUS = {"timeout_s": float, "join_timeout_s": float, "barrier": str, "security": dict}
_SECURITY = {"tls": str}
_PARTICIPANT = {"name": str, "module": str, "module_dir": str, "params": dict, "external": bool}


def _check_type(source: str, where: str, value: Any, expected: type) -> Any:
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        try:
            return float(value)
        except OverflowError:  # an integer beyond any float
            raise ScenarioError(f"{source}: {where}: must be a finite number, got {value}") from None
    if expected is int and isinstance(value, bool):
        raise ScenarioError(f"{source}: {where}: expected an integer, got {value!r}")
    if not isinstance(value, expected):
        kind = {str: "a string", int: "an integer", float: "a number", dict: "a table",
                list: "an array of tables", bool: "true or false"}[expected]
        raise ScenarioError(f"{source}: {where}: expected {kind}, got {value!r}")
    return value


def _check_table(source: str, where: str, table: dict, schema: dict) -> dict:
    out = {}
    for key, value in table.items():
        path = f"{where}.{key}" if where else key
        if key not in schema:
            raise ScenarioError(f"{source}: {path}: unknown key{nearest(key, schema)}")
        out[key] = _check_type(source, path, value, schema[key])
    return out


def _check_module(source: str, where: str, module: str, module_dir: str = "") -> tuple[Any, str]:
    """Find and import a participant's module; return it and the folder it came from."""
    try:
        folder = modules.locate(module, Path(source).parent, module_dir)
        loaded = modules.load_participant_module(module, folder)
    except modules.ModuleNotFound as exc:
        raise ScenarioError(f"{source}: {where}: {exc}") from None
    except Exception as exc:  # a broken participant module is a scenario error here
        raise ScenarioError(f"{source}: {where}: importing {module!r} failed: {exc}") from exc
    if not callable(getattr(loaded, "create", None)):
        raise ScenarioError(f"{source}: {where}: module {module!r} defines no create(context)")
    return loaded, folder


def check_parameters(scenario: Scenario) -> dict[str, Any]:
    """Parse every participant's parameters as its module declares them, then check the
    references between participants; return the parsed ``Params`` by participant name.

    Raises
    ------
    ScenarioError
        ``<file>: participants[i].params.<key> (participant '<name>'): <reason>``.
    """
    parsed = {}
    for index, spec in enumerate(scenario.participants):
        module, _ = _check_module(scenario.source, f"participants[{index}].module", spec.module, spec.module_dir)
        try:
            parsed[spec.name] = parse_params(params_class(module), spec.params)
        except ParamError as exc:
            raise ScenarioError(
                f"{scenario.source}: participants[{index}].{exc.path} (participant {spec.name!r}): {exc.reason}"
            ) from None
    for spec in scenario.participants:  # rates that must divide the bus step
        check_step = getattr(parsed[spec.name], "check_step", None)
        if callable(check_step):
            try:
                check_step(scenario.step_us)
            except ValueError as exc:
                raise ScenarioError(f"{scenario.source}: step_s: {scenario.step_s:g} s does not suit "
                                    f"participant {spec.name!r}: {exc}") from None
    index_of = {spec.name: i for i, spec in enumerate(scenario.participants)}
    for name, path, reason in check_references(parsed):
        raise ScenarioError(
            f"{scenario.source}: participants[{index_of[name]}].{path} (participant {name!r}): {reason}")
    return parsed


def parse_scenario(data: dict, source: str, default_name: str, folder: Path | None = None) -> Scenario:
    """Validate the parsed TOML ``data`` of a scenario read from ``source`` (how errors name
    it); relative paths in it are resolved against ``folder`` (default: ``source``'s)."""
    top = _check_table(source, "", data, _TOP)
    bus = _check_table(source, "bus", top.pop("bus", {}), _BUS)
    security = _check_table(source, "bus.security", bus.pop("security", {}), _SECURITY)
    folder = Path(source).parent if folder is None else folder
    tls_dir = str(folder / security["tls"]) if security.get("tls") else ""
    raw_participants = top.pop("participants", [])
    if not raw_participants:
        raise ScenarioError(f"{source}: participants: a scenario needs at least one participant")
    participants = []
    seen = set()
    for index, raw in enumerate(raw_participants):
        where = f"participants[{index}]"
        if not isinstance(raw, dict):
            raise ScenarioError(f"{source}: {where}: expected a table")
        table = _check_table(source, where, raw, _PARTICIPANT)
        for required in ("name", "module"):
            if required not in table:
                raise ScenarioError(f"{source}: {where}.{required}: missing")
        name = table["name"]
        if not name or not set(name) <= NAME_CHARS:
            raise ScenarioError(f"{source}: {where}.name: {name!r} must be letters, digits, _ or -")
        if name in seen:
            raise ScenarioError(f"{source}: {where}.name: duplicate participant {name!r}")
        seen.add(name)
        _, module_dir = _check_module(source, f"{where}.module", table["module"], table.get("module_dir", ""))
        participants.append(ParticipantSpec(name, table["module"], table.get("params", {}),
                                            table.get("external", False), module_dir))
    scenario = Scenario(
        name=top.get("name", default_name),
        source=source,
        seed=top.get("seed", 0),
        step_s=top.get("step_s", 0.01),
        duration_s=top.get("duration_s", 10.0),
        rtf=top.get("rtf", 0.0),
        timeout_s=bus.get("timeout_s", 10.0),
        join_timeout_s=bus.get("join_timeout_s", 30.0),
        barrier=bus.get("barrier", AUTO),
        tls_dir=tls_dir,
        description=top.get("description", ""),
        participants=tuple(participants),
    )
    return check_values(scenario)


def check_values(scenario: Scenario) -> Scenario:
    """Range checks that apply after overrides too (the bounds and their reasons: docs/sdk.md);
    the scenario returned carries the tables :func:`share_scenario` hands out."""
    src = scenario.source
    _check_step(src, scenario.step_s)
    if scenario.duration_s != math.inf and not 0 < scenario.duration_s <= MAX_DURATION_S:
        raise ScenarioError(f"{src}: duration_s: must be positive and at most {MAX_DURATION_S:g} s "
                            f"(or inf: run until stopped), got {scenario.duration_s!r}")
    if scenario.steps == 0:
        raise ScenarioError(f"{src}: duration_s: {scenario.duration_s!r} s is shorter than one bus step "
                            f"(step_s = {scenario.step_s:g} s)")
    if not (math.isfinite(scenario.rtf) and scenario.rtf >= 0):
        raise ScenarioError(f"{src}: rtf: must be a finite number >= 0 (0 = as fast as possible), "
                            f"got {scenario.rtf!r}")
    for field_name in ("timeout_s", "join_timeout_s"):
        value = getattr(scenario, field_name)
        if not 0 < value <= MAX_TIMEOUT_S:
            raise ScenarioError(f"{src}: bus.{field_name}: must be positive and at most {MAX_TIMEOUT_S:g} s "
                                f"(one day), got {value!r}")
    if not 0 <= scenario.seed <= MAX_SEED:
        raise ScenarioError(f"{src}: seed: must be an integer from 0 to 2**63 - 1 (TOML's integers), "
                            f"got {scenario.seed}")
    if scenario.barrier not in SCENARIO_CHOICES:
        raise ScenarioError(f"{src}: bus.barrier: must be one of {', '.join(SCENARIO_CHOICES)}, got {scenario.barrier!r}")
    scenario = share_scenario(scenario)
    check_parameters(scenario)
    return scenario


def share_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` with every participant that asks for it (``Params.scenario_field``) given
    the other participants' ``{name: {"module", "params"}}`` in that field (module docstring).

    The tables travel in the participant's parameters, so both buses hand it the same ones.
    """
    wanted = {}
    for index, spec in enumerate(scenario.participants):
        module, _ = _check_module(scenario.source, f"participants[{index}].module", spec.module, spec.module_dir)
        name = getattr(params_class(module), "scenario_field", None)
        if name:
            wanted[spec.name] = name
    if not wanted:
        return scenario
    tables = {spec.name: {"module": spec.module,
                          "params": {k: v for k, v in spec.params.items() if k != wanted.get(spec.name)}}
              for spec in scenario.participants}
    specs = tuple(replace(spec, params={**spec.params, wanted[spec.name]: {
        other: table for other, table in tables.items() if other != spec.name}})
                  if spec.name in wanted else spec for spec in scenario.participants)
    return replace(scenario, participants=specs)


def _check_step(src: str, step_s: float) -> None:
    """The bus step: a whole, positive number of microseconds, at most MAX_STEP_S."""
    if not (math.isfinite(step_s) and step_s > 0):
        raise ScenarioError(f"{src}: step_s: must be a positive finite number, got {step_s!r}")
    if step_s > MAX_STEP_S:
        raise ScenarioError(f"{src}: step_s: must be at most {MAX_STEP_S:g} s, got {step_s!r}")
    step_us = round(step_s * 1e6)
    if step_us == 0:
        raise ScenarioError(f"{src}: step_s: {step_s!r} rounds to 0 us (the bus clock counts whole "
                            f"microseconds: the smallest step is 1e-06 s)")
    if abs(step_us - step_s * 1e6) > 1e-6:
        raise ScenarioError(f"{src}: step_s: must be a whole number of microseconds, got {step_s!r}")


def bundled_scenarios() -> dict[str, Path]:
    """Bundled scenario names mapped to their files: the ``*.toml`` of the application's
    scenario packages (:func:`bridge.application.scenario_packages`), the first package's
    file where two share a name."""
    found: dict[str, Path] = {}
    for package in application.scenario_packages():
        folder = importlib.resources.files(package)
        for entry in sorted(folder.iterdir(), key=lambda e: e.name):
            if entry.name.endswith(".toml"):
                found.setdefault(Path(entry.name).stem, Path(str(entry)))
    return found


def resolve(name_or_path: str) -> Path:
    """The file of a bundled scenario name or of a path."""
    bundled = bundled_scenarios()
    if name_or_path in bundled:
        return bundled[name_or_path]
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"{name_or_path}: no such scenario file")
        return path
    raise ScenarioError(f"{name_or_path}: not a bundled scenario ({', '.join(bundled)}) nor a TOML file"
                        f"{_did_you_mean(name_or_path, bundled)}")


def _label(path: Path) -> str:
    """How errors name a scenario file: a bundled scenario by its name (not by where it is
    installed), any other file by its path as given."""
    resolved = path.resolve()
    for name, bundled in bundled_scenarios().items():
        if bundled.resolve() == resolved:
            return name
    return str(path)


def load(name_or_path: str) -> Scenario:
    """Read and validate a bundled scenario or a scenario file."""
    path = resolve(name_or_path)
    label = _label(path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{label}: not valid TOML: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{label}: cannot read: {exc}") from exc
    return parse_scenario(data, label, path.stem, folder=path.parent)


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(scenario: Scenario, assignments: list[str]) -> Scenario:
    """Apply ``--set key=value`` assignments.

    ``key`` is a top-level field (``seed``), ``bus.<field>``, or ``<participant>.<param>``
    (dots go deeper into nested parameter tables). ``value`` is read as a TOML value, or
    as a plain string when it is not one.
    """
    src = scenario.source
    for assignment in assignments:
        key, sep, text = assignment.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"--set {assignment}: expected key=value")
        value = _parse_value(text.strip())
        head, _, rest = key.partition(".")
        where = f"--set {key}"
        if not rest and head in _TOP and head not in ("bus", "participants"):
            scenario = replace(scenario, **{head: _check_type(src, where, value, _TOP[head])})
        elif head == "bus" and rest in _BUS and rest != "security":
            scenario = replace(scenario, **{rest: _check_type(src, where, value, _BUS[rest])})
        elif rest and head in {p.name for p in scenario.participants}:
            specs = []
            for spec in scenario.participants:
                if spec.name == head:
                    params = _set_nested(dict(spec.params), rest.split("."), value)
                    spec = replace(spec, params=params)
                specs.append(spec)
            scenario = replace(scenario, participants=tuple(specs))
        else:
            raise ScenarioError(f"{src}: {where}: unknown key{_nearest_override(scenario, key)}")
    return check_values(scenario)


def _nearest_override(scenario: Scenario, key: str) -> str:
    """"; did you mean 'x'?" for the valid ``--set`` key nearest to ``key`` (a top-level
    field, ``bus.<field>``, or a participant's name before ``.<param>``), else what keys
    look like."""
    head, _, rest = key.partition(".")
    names = [p.name for p in scenario.participants]
    if not rest:
        hint = _did_you_mean(key, [k for k in _TOP if k not in ("bus", "participants")])
    elif head == "bus":
        hint = _did_you_mean(key, [f"bus.{k}" for k in _BUS if k != "security"])
    else:  # the parameter itself is checked against the participant's declaration later
        close = difflib.get_close_matches(head, names, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0] + '.' + rest!r}?" if close else ""
    return hint or (f" (a top-level field, bus.<field>, or one of {', '.join(names)} "
                    f"followed by .<param>)")


def _did_you_mean(text: str, valid: Iterable[str]) -> str:
    """"; did you mean 'x'?" for the entry of ``valid`` closest to ``text``, or ""."""
    close = difflib.get_close_matches(text, list(valid), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def mark_external(scenario: Scenario, names: list[str]) -> Scenario:
    """Mark participants ``names`` as started elsewhere (``--external``)."""
    known = {p.name for p in scenario.participants}
    for name in names:
        if name not in known:
            raise ScenarioError(
                f"{scenario.source}: --external {name}: no such participant "
                f"(one of {', '.join(sorted(known))})"
            )
    specs = tuple(replace(p, external=p.external or p.name in names) for p in scenario.participants)
    return replace(scenario, participants=specs)


def _set_nested(params: dict, path: list[str], value: Any) -> dict:
    head, rest = path[0], path[1:]
    if rest:
        inner = params.get(head, {})
        params[head] = _set_nested(dict(inner) if isinstance(inner, dict) else {}, rest, value)
    else:
        params[head] = value
    return params
