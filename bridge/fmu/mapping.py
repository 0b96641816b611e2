"""What the bus offers an FMU input: the schema fields of a key, with their units and types.

An input row of the mapping table names a key and a field of the payload on it:
``state/<body>`` (:class:`bridge.schemas.state.BodyState`), ``mocap/<body>``
(:class:`bridge.schemas.mocap.MocapSample`) or ``fmu/<participant>``
(:class:`bridge.schemas.fmu.FmuOutputs`, a field is one of its output names). A vector
field takes an index: ``position[2]`` is z.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import NamedTuple

from bridge.params import nearest
from bridge.schemas.fmu import FmuOutputs
from bridge.schemas.mocap import MocapSample
from bridge.schemas.state import BodyState


class Field(NamedTuple):
    """A field of a schema: its unit (None: dimensionless or unknown), type and length."""

    unit: str | None
    kind: type
    length: int = 0  # 0: a scalar


_STATE = {
    "position": Field("m", float, 3), "velocity": Field("m/s", float, 3),
    "attitude_q": Field(None, float, 4), "angular_rate": Field("rad/s", float, 3),
    "acceleration": Field("m/s^2", float, 3), "armed": Field(None, bool), "on_ground": Field(None, bool),
    "system_id": Field(None, int), "load_position": Field("m", float, 3),
    "load_velocity": Field("m/s", float, 3), "load_mode": Field(None, int),
    "cable_tension_n": Field("N", float),
}
_MOCAP = {"position": Field("m", float, 3), "attitude_q": Field(None, float, 4),
          "load_position": Field("m", float, 3)}
SOURCES = {"state": (BodyState.decode, _STATE), "mocap": (MocapSample.decode, _MOCAP),
           "fmu": (FmuOutputs.decode, None)}
_SELECTOR = re.compile(r"^(\w+)(?:\[(\d+)\])?$")


class Source(NamedTuple):
    """How to read one input from the inbox: key, decoder, value picker, unit, type."""

    key: str
    decoder: Callable[[bytes], object]
    pick: Callable[[object], float]
    unit: str | None
    kind: type


def source(key: str, field: str) -> Source:
    """The :class:`Source` of ``field`` on ``key``; ValueError with the reason if none."""
    parts = key.split("/")
    family = parts[0]
    if family not in SOURCES or len(parts) != 2 or not parts[1]:
        raise ValueError(f"key {key!r} is not one of state/<body>, mocap/<body>, fmu/<participant>")
    decoder, fields = SOURCES[family]
    if fields is None:  # another FMU's outputs: the name is the field
        return Source(key, decoder, lambda value, name=field: float(value.get(name)), None, float)
    match = _SELECTOR.match(field)
    name = match.group(1) if match else field
    if match is None or name not in fields:
        raise ValueError(f"{family} has no field {field!r}{nearest(name, fields)}")
    spec = fields[name]
    index = match.group(2)
    if spec.length and index is None:
        raise ValueError(f"field {name!r} is a vector of {spec.length}: give an index, e.g. {name}[0]")
    if index is not None and not (spec.length and int(index) < spec.length):
        raise ValueError(f"index {index} out of range for field {name!r} (length {spec.length or 1})")
    if index is None:
        def pick(value, name=name):
            return float(getattr(value, name))
    else:
        def pick(value, name=name, i=int(index)):
            vector = getattr(value, name)
            return float("nan") if vector is None else float(vector[i])
    return Source(key, decoder, pick, spec.unit, spec.kind)
