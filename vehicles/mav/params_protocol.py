"""A small PX4 parameter table and the MAVLink parameter protocol (encoding and service).

PX4 sends INT32 parameters *bytewise* in the float ``param_value`` field (the four bytes
of the int32 reinterpreted as a float32, MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE);
QGC and MAVSDK decode it that way for a PX4 autopilot.
"""

from __future__ import annotations

import dataclasses
import math
import struct

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.outbox import Outbox

PARAM_TYPES = {"INT32": mavlink.MAV_PARAM_TYPE_INT32, "REAL32": mavlink.MAV_PARAM_TYPE_REAL32}


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (<= 16 chars), PX4 type ("INT32" or "REAL32"), default, bounds."""

    name: str
    type: str
    default: float
    minimum: float
    maximum: float

    def __post_init__(self) -> None:
        if len(self.name) > 16 or self.type not in PARAM_TYPES:
            raise ValueError(f"bad parameter spec {self.name!r} ({self.type})")
        if not self.minimum <= self.default <= self.maximum:
            raise ValueError(f"default of {self.name} outside [{self.minimum}, {self.maximum}]")

    @property
    def mav_type(self) -> int:
        """MAV_PARAM_TYPE of this parameter."""
        return PARAM_TYPES[self.type]


def encode_param_value(value: float, type_name: str) -> float:
    """Float carried in PARAM_VALUE.param_value (bytewise for INT32)."""
    if type_name == "INT32":
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def decode_param_value(wire: float, type_name: str) -> float:
    """Inverse of :func:`encode_param_value`; raises ValueError on an unrepresentable float."""
    if type_name == "INT32":
        return float(struct.unpack("<i", struct.pack("<f", wire))[0])
    return float(wire)


def param_id_text(param_id: bytes | str) -> str:
    """PARAM_*.param_id as text (char[16], NUL-padded, may lack the terminator)."""
    if isinstance(param_id, bytes):
        param_id = param_id.split(b"\x00", 1)[0].decode("ascii", errors="replace")
    return param_id.split("\x00", 1)[0]


class ParamTable:
    """Ordered parameter values; index order is the order of ``specs``.

    Parameters
    ----------
    specs : sequence of ParamSpec
        The table; names must be unique.
    """

    def __init__(self, specs: list[ParamSpec] | tuple[ParamSpec, ...]) -> None:
        self._specs = {spec.name: spec for spec in specs}
        if len(self._specs) != len(specs):
            raise ValueError("duplicate parameter names")
        self._names = [spec.name for spec in specs]
        self._values = {spec.name: float(spec.default) for spec in specs}

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: str) -> bool:
        return name in self._specs

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names in index order."""
        return tuple(self._names)

    def spec(self, name: str) -> ParamSpec:
        """Specification of ``name`` (KeyError if unknown)."""
        return self._specs[name]

    def index_of(self, name: str) -> int:
        """Index of ``name`` in the table."""
        return self._names.index(name)

    def get(self, name: str) -> float:
        """Current value of ``name`` (KeyError if unknown)."""
        return self._values[name]

    def value_or(self, name: str, default: float) -> float:
        """Current value of ``name``, or ``default`` for a kind without the parameter."""
        return self._values[name] if name in self._values else default

    def set(self, name: str, value: float) -> str | None:
        """Set ``name`` to ``value``; returns None, or why the value was refused."""
        spec = self._specs.get(name)
        if spec is None:
            return f"unknown parameter {name}"
        if not math.isfinite(value):
            return f"{name}: non-finite value"
        if spec.type == "INT32" and value != int(value):
            return f"{name}: not an integer"
        if not spec.minimum <= value <= spec.maximum:
            return f"{name}: {value:g} outside [{spec.minimum:g}, {spec.maximum:g}]"
        self._values[name] = float(value)
        return None

    def value_message(self, name: str) -> mavlink.MAVLink_param_value_message:
        """PARAM_VALUE for ``name`` with its current value."""
        spec = self._specs[name]
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"), encode_param_value(self._values[name], spec.type),
            spec.mav_type, len(self._names), self._names.index(name))


def specs_from_toml(table: dict[str, list]) -> list[ParamSpec]:
    """ParamSpecs from a TOML table ``NAME = [type, default, min, max]``."""
    return [ParamSpec(name, str(t), float(d), float(lo), float(hi))
            for name, (t, d, lo, hi) in table.items()]


class ParamService:
    """The parameter micro-service of one vehicle: PARAM_REQUEST_LIST / _READ and PARAM_SET.

    Parameters
    ----------
    params : ParamTable
        The live table.
    outbox : Outbox
        Where PARAM_VALUE and refusals go (:mod:`vehicles.mav.outbox`).
    """

    def __init__(self, params: ParamTable, outbox: Outbox) -> None:
        self._params = params
        self._out = outbox

    def handle(self, msg: mavlink.MAVLink_message) -> None:
        """Answer one PARAM_REQUEST_LIST, PARAM_REQUEST_READ or PARAM_SET."""
        params, out, kind = self._params, self._out, msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            for name in params.names:
                out.send(params.value_message(name))
        elif kind == "PARAM_REQUEST_READ":
            if msg.param_index >= 0:
                if msg.param_index < len(params):
                    out.send(params.value_message(params.names[msg.param_index]))
                return
            name = param_id_text(msg.param_id)
            if name in params:
                out.send(params.value_message(name))
        elif kind == "PARAM_SET":
            self._set(msg)

    def _set(self, msg: mavlink.MAVLink_message) -> None:
        params, out = self._params, self._out
        name = param_id_text(msg.param_id)
        if name not in params:
            out.counters.rejected_params += 1
            out.statustext(mavlink.MAV_SEVERITY_WARNING, f"PARAM_SET: unknown {name}")
            return
        try:
            value = decode_param_value(msg.param_value, params.spec(name).type)
        except (OverflowError, ValueError, TypeError):
            value = math.nan
        problem = params.set(name, value)
        if problem is not None:
            out.counters.rejected_params += 1
            out.statustext(mavlink.MAV_SEVERITY_WARNING, f"PARAM_SET refused: {problem}")
        out.send(params.value_message(name))  # echo: the new value, or the unchanged one
