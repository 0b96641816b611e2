"""Participant parameters as declared data: one frozen dataclass per participant module.

A participant module declares ``Params``, a frozen dataclass whose fields are made with
:func:`param` (type from the annotation; unit, allowed range, choices, the dissertation's
symbol and a one-line description beside it). The SDK parses the scenario's
``[participants.params]`` table into it before step 0 (:func:`parse_params`); an unknown
key, a wrong type or an out-of-range value is a :class:`ParamError` naming the TOML path
and the nearest valid key, and nothing runs. The participant reads ``context.params``,
the parsed instance, and parses nothing itself.

Supported annotations: ``bool``, ``int``, ``float``, ``str``; ``tuple[float, float, float]``
(a fixed-length array) and ``tuple[X, ...]`` (any length) of those or of tables; a nested
frozen dataclass (a sub-table, parsed recursively); ``X | None`` (absent means None; TOML
has no null, so for a non-string X the string ``"none"`` also means None: ``--set k=none``);
``dict`` (a free table, optionally restricted to ``keys``).

Every number must be finite unless its field says ``allow_inf=True`` (``inf`` meaning
"unbounded" there); ``nan`` never passes; an integer must fit in 64 bits (TOML's range).

A ``__post_init__`` checks what depends on several fields or on files; it raises
``ParamError(field, reason)`` to name the field, or ``ValueError`` for the table.

A ``Params`` whose rates must divide the bus step defines ``check_step(step_us)``, raising
``ValueError``; the scenario check calls it (bridge.scenario.check_parameters).

References between participants: a field with ``ref="body"`` (or ``"system_id"``,
``"participant"``) must name something another participant of the scenario provides;
a ``Params`` says what it provides with a ``provides(name)`` method (see
:func:`provided`). :func:`check_references` checks them over the whole scenario.

Example
-------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Params:
...     arm_at_s: float = param(0.5, unit="s", ge=0, doc="when to arm")
...     method: str = param("takeoff", choices=("takeoff", "offboard"))
>>> parse_params(Params, {"arm_at_s": 1}).arm_at_s
1.0
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Any

PARAM_KEY = "skyground.param"
REFERENCE_KINDS = ("participant", "body", "system_id")
INT_MIN, INT_MAX = -(2**63), 2**63 - 1  # TOML's integer range: a run's scenario.toml must read back


class ParamError(ValueError):
    """A parameter value the participant cannot run with.

    Attributes
    ----------
    path : str
        Dotted path below the participant's table, e.g. ``params.load.mass_kg``.
    reason : str
        What is wrong, for a user.
    """

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = path
        self.reason = reason


@dataclasses.dataclass(frozen=True)
class Spec:
    """What :func:`param` records beside a field (see :func:`param`)."""

    unit: str = ""
    doc: str = ""
    symbol: str = ""
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: tuple | None = None
    ref: str | None = None
    keys: tuple[str, ...] | None = None
    allow_inf: bool = False


def param(default: Any = dataclasses.MISSING, *, unit: str = "", doc: str = "", symbol: str = "",
          ge: float | None = None, gt: float | None = None, le: float | None = None,
          lt: float | None = None, choices: Iterable | None = None, ref: str | None = None,
          keys: Iterable[str] | None = None, allow_inf: bool = False,
          default_factory: Any = dataclasses.MISSING) -> Any:
    """A declared parameter: a dataclass field with its unit, range and meaning.

    Parameters
    ----------
    default, default_factory
        As for :func:`dataclasses.field`; neither makes the parameter required.
    unit : str
        SI unit ("m", "s", "kg", "rad/s", ...); "" for dimensionless.
    doc : str
        One line for ``skyground run --describe``.
    symbol : str
        The dissertation's symbol and equation, e.g. ``"m_l (2.41)"``.
    ge, gt, le, lt : float, optional
        Bounds on a number (or on every number of an array).
    choices : iterable, optional
        The allowed values.
    ref : str, optional
        The value (or every element) names a ``"participant"``, ``"body"`` or
        ``"system_id"`` of the scenario.
    keys : iterable of str, optional
        For a ``dict`` field: the keys it may hold.
    allow_inf : bool
        Accept ``inf`` (and ``-inf`` where the bounds allow it) for a number that means
        "unbounded" there. Without it every number must be finite; ``nan`` never passes.
    """
    if ref is not None and ref not in REFERENCE_KINDS:
        raise ValueError(f"ref must be one of {REFERENCE_KINDS}, not {ref!r}")
    spec = Spec(unit, doc, symbol, ge, gt, le, lt, tuple(choices) if choices is not None else None,
                ref, tuple(keys) if keys is not None else None, allow_inf)
    return dataclasses.field(default=default, default_factory=default_factory,
                             metadata={PARAM_KEY: spec})


def spec_of(f: dataclasses.Field) -> Spec:
    return f.metadata.get(PARAM_KEY, Spec())


@dataclasses.dataclass(frozen=True)
class NoParams:
    """The parameters of a participant that declares none: the table must be empty."""


def params_class(module: Any) -> type:
    """The ``Params`` dataclass a participant module declares (:class:`NoParams` if none)."""
    cls = getattr(module, "Params", NoParams)
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise TypeError(f"{module.__name__}.Params must be a dataclass")
    return cls


def nearest(key: str, valid: Iterable[str]) -> str:
    """" (did you mean 'x'?)" for the closest valid key, or the list of valid keys."""
    valid = list(valid)
    close = difflib.get_close_matches(key, valid, n=1, cutoff=0.5)
    if close:
        return f"; did you mean {close[0]!r}?"
    return f"; valid: {', '.join(valid)}" if valid else "; this table takes no keys"


_KIND = {bool: "true or false", int: "an integer", float: "a number", str: "a string",
         dict: "a table"}


def _describe_type(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        return _describe_type(inner[0]) if len(inner) == 1 else " or ".join(map(_describe_type, inner))
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"an array of {_plural(args[0])}"
        return f"an array of {len(args)} {_plural(args[0])}"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return _KIND.get(tp, getattr(tp, "__name__", str(tp)))


def _plural(tp: Any) -> str:
    if typing.get_origin(tp) is tuple:
        return "arrays"
    return {bool: "booleans", int: "integers", float: "numbers", str: "strings"}.get(
        tp, "tables" if dataclasses.is_dataclass(tp) else _describe_type(tp))


def _check_bounds(path: str, value: float, spec: Spec) -> None:
    if isinstance(value, float) and math.isnan(value):
        raise ParamError(path, "must be a number, got nan")
    if isinstance(value, float) and math.isinf(value) and not spec.allow_inf:
        raise ParamError(path, f"must be a finite number, got {value!r}")
    if isinstance(value, int) and not INT_MIN <= value <= INT_MAX:
        raise ParamError(path, f"must fit in 64 bits (TOML's integers), got {value}")
    for bound, ok, words in ((spec.ge, lambda v, b: v >= b, ">="), (spec.gt, lambda v, b: v > b, ">"),
                             (spec.le, lambda v, b: v <= b, "<="), (spec.lt, lambda v, b: v < b, "<")):
        if bound is not None and not ok(value, bound):
            raise ParamError(path, f"must be {words} {bound:g}, got {value!r}")


def _convert(path: str, value: Any, tp: Any, spec: Spec) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None or (value == "none" and inner[0] is not str):
            return None
        return _convert(path, value, inner[0], spec)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ParamError(path, f"expected {_describe_type(tp)}, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            element_types = [args[0]] * len(value)
        else:
            if len(value) != len(args):
                raise ParamError(path, f"expected {_describe_type(tp)}, got {len(value)}: {value!r}")
            element_types = list(args)
        return tuple(_convert(f"{path}[{i}]", v, t, spec) for i, (v, t) in enumerate(zip(value, element_types)))
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ParamError(path, f"expected a table, got {value!r}")
        return parse_params(tp, value, path)
    if tp is dict or origin is dict:
        if not isinstance(value, Mapping):
            raise ParamError(path, f"expected a table, got {value!r}")
        if spec.keys is not None:
            for key in value:
                if key not in spec.keys:
                    raise ParamError(f"{path}.{key}", "unknown key" + nearest(key, spec.keys))
        return dict(value)
    if tp is Any:
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamError(path, f"expected a number, got {value!r}")
        try:
            value = float(value)
        except OverflowError:  # an integer beyond any float
            raise ParamError(path, f"must be a finite number, got {value}") from None
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer() and abs(value) <= INT_MAX:
                value = int(value)
            else:
                raise ParamError(path, f"expected an integer, got {value!r}")
    elif tp in (bool, str):
        if not isinstance(value, tp):
            raise ParamError(path, f"expected {_KIND[tp]}, got {value!r}")
    else:
        raise TypeError(f"{path}: unsupported parameter type {tp!r}")
    if tp in (int, float):
        _check_bounds(path, value, spec)
    if spec.choices is not None and value not in spec.choices:
        raise ParamError(path, f"must be one of {', '.join(map(repr, spec.choices))}, got {value!r}"
                         + (nearest(value, spec.choices) if isinstance(value, str) else ""))
    return value


def parse_params(cls: type, raw: Mapping[str, Any], path: str = "params") -> Any:
    """Parse the TOML table ``raw`` into the declared dataclass ``cls``.

    Raises
    ------
    ParamError
        Naming ``path.<key>`` for an unknown key (with the nearest valid one), a missing
        required key, a wrong type or an out-of-range value.
    """
    if not isinstance(raw, Mapping):
        raise ParamError(path, f"expected a table, got {raw!r}")
    hints = typing.get_type_hints(cls)
    declared = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in raw:
        if key not in declared:
            raise ParamError(f"{path}.{key}", "unknown parameter" + nearest(key, declared))
    values = {}
    for name, f in declared.items():
        where = f"{path}.{name}"
        if name in raw:
            values[name] = _convert(where, raw[name], hints[name], spec_of(f))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ParamError(where, f"missing (expected {_describe_type(hints[name])})")
    try:
        instance = cls(**values)
    except ParamError as exc:  # a __post_init__ check naming its field
        raise ParamError(f"{path}.{exc.path}", exc.reason) from None
    except (ValueError, TypeError) as exc:  # a __post_init__ cross-field check
        raise ParamError(path, str(exc)) from None
    return instance


# --- references between participants ---------------------------------------------------
def provided(params: Any, name: str) -> dict[str, set]:
    """What participant ``name`` offers others to refer to: its name, bodies, system ids.

    A ``Params`` may define ``provides(name) -> {"body": {...}, "system_id": {...}}``; by
    default a participant provides only its own name.
    """
    out: dict[str, set] = {kind: set() for kind in REFERENCE_KINDS}
    out["participant"].add(name)
    hook = getattr(params, "provides", None)
    if callable(hook):
        for kind, values in hook(name).items():
            out.setdefault(kind, set()).update(values)
    return out


def references(params: Any, path: str = "params") -> list[tuple[str, str, Any]]:
    """Every ``(path, kind, value)`` reference declared with ``ref=`` in ``params``."""
    out = []
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        where = f"{path}.{f.name}"
        spec = spec_of(f)
        if spec.ref is not None and value is not None:
            items = value if isinstance(value, tuple) else (value,)
            out.extend((f"{where}[{i}]" if isinstance(value, tuple) else where, spec.ref, v)
                       for i, v in enumerate(items))
        elif dataclasses.is_dataclass(value):
            out.extend(references(value, where))
        elif isinstance(value, tuple):
            for i, item in enumerate(value):
                if dataclasses.is_dataclass(item):
                    out.extend(references(item, f"{where}[{i}]"))
    return out


def check_references(parsed: Mapping[str, Any]) -> list[tuple[str, str, str]]:
    """Check every reference of every participant against what the others provide.

    Parameters
    ----------
    parsed : mapping
        Participant name -> its parsed ``Params``.

    Returns
    -------
    list of (participant, path, reason)
        Unresolved references, in scenario order.
    """
    offered: dict[str, set] = {kind: set() for kind in REFERENCE_KINDS}
    for name, params in parsed.items():
        for kind, values in provided(params, name).items():
            offered.setdefault(kind, set()).update(values)
    problems = []
    for name, params in parsed.items():
        for path, kind, value in references(params):
            if value not in offered[kind]:
                known = sorted(map(str, offered[kind]))
                words = {"body": "no body", "system_id": "no vehicle with MAVLink system id",
                         "participant": "no participant"}[kind]
                hint = nearest(str(value), known) if known else "; the scenario has none"
                problems.append((name, path, f"{words} {value!r} in this scenario{hint}"))
    return problems


# --- describing ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ParamRow:
    """One line of ``--describe``."""

    path: str
    kind: str
    unit: str
    default: str
    allowed: str
    symbol: str
    doc: str


def _allowed(spec: Spec) -> str:
    parts = []
    if spec.choices is not None:
        parts.append("|".join(map(str, spec.choices)))
    for bound, words in ((spec.ge, ">="), (spec.gt, ">"), (spec.le, "<="), (spec.lt, "<")):
        if bound is not None:
            parts.append(f"{words}{bound:g}")
    if spec.allow_inf:
        parts.append("inf allowed")
    if spec.ref:
        parts.append(f"a {spec.ref}")
    return " ".join(parts)


def describe(cls: type, path: str = "") -> list[ParamRow]:
    """Every declared parameter of ``cls`` (nested tables flattened), for a user."""
    rows = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        where = f"{path}{f.name}"
        spec = spec_of(f)
        tp = hints[f.name]
        if f.default is not dataclasses.MISSING:
            default = repr(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            default = repr(f.default_factory())
        else:
            default = "(required)"
        rows.append(ParamRow(where, _describe_type(tp), spec.unit, default, _allowed(spec),
                             spec.symbol, spec.doc))
        inner = [a for a in typing.get_args(tp) if dataclasses.is_dataclass(a)] or (
            [tp] if dataclasses.is_dataclass(tp) else [])
        for sub in inner:
            rows.extend(describe(sub, f"{where}."))
    return rows
