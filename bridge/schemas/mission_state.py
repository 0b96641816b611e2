"""``mission/<participant>/state``: what a mission is doing, for the recording and the live view.

One definition per topic, like the other schemas (docs/architecture.md, "Keys"). A mission
publishes one per step it has something to show: its mode by name, its numbers (the
columns of its own CSV: references, estimates, commands, with their unit in the name) and
the points it steers to and the regions it knows (obstacles; ENU, m), which the Foxglove
scene draws (:mod:`bridge.foxglove_channels`).
No participant subscribes to it: it is read by the participant that records or serves the
run, so publishing it changes nothing any other participant computes.

JSON bytes (readable to a zenoh observer, validated by :data:`JSON_SCHEMA`), with the schema
``version`` and a ``schema`` tag so a message decoded with the wrong schema fails loudly.

==============================  ======================  ================================
key                             payload                 publisher
==============================  ======================  ================================
``mission/<participant>/state`` :class:`MissionState`   mission.lift.participant,
                                                        mission.relays.learning_relay
==============================  ======================  ================================
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from bridge.schemas.clock import SchemaError
from bridge.schemas.keys import mission_state_key  # built with every other key

__all__ = ["JSON_SCHEMA", "VERSION", "MissionState", "Prism", "mission_state_key"]

VERSION = 1
_TAG = "mission_state"
_NUMBER = {"type": ["number", "integer", "boolean", "null"]}

JSON_SCHEMA: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "skyground.MissionState",
    "description": "a mission's mode, numbers and target points at t_us (key mission/<participant>/state)",
    "type": "object",
    "properties": {
        "version": {"const": VERSION},
        "schema": {"const": _TAG},
        "t_us": {"type": "integer", "minimum": 0, "description": "sim time of the step, µs"},
        "mission": {"type": "string", "description": "mission kind (lift, relays, ...)"},
        "mode": {"type": "string", "description": "the mission's mode by name"},
        "values": {"type": "object", "additionalProperties": _NUMBER,
                   "description": "numbers by name, the unit in the name (x_ref_m, mass_estimate_kg); "
                   "null for a non-finite number"},
        "points": {"type": "object", "description": "points the mission steers to, ENU, m",
                   "additionalProperties": {"type": "array", "items": {"type": "number"},
                                            "minItems": 3, "maxItems": 3}},
        "prisms": {"type": "object", "description": "regions the mission knows (obstacles): convex polygons "
                   "in x-y, ENU, m, extruded from the ground to height_m",
                   "additionalProperties": {
                       "type": "object", "required": ["vertices", "height_m"], "additionalProperties": False,
                       "properties": {"vertices": {"type": "array", "minItems": 3, "items": {
                           "type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}},
                           "height_m": {"type": "number", "minimum": 0}}}},
    },
    "required": ["version", "schema", "t_us", "mission", "mode", "values", "points", "prisms"],
    "additionalProperties": False,
}


def _finite(value: float | int | bool | None) -> float | int | bool | None:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@dataclass(frozen=True)
class Prism:
    """A convex polygon in x-y (``vertices``, m, ENU) extruded from the ground to ``height_m``."""

    vertices: tuple[tuple[float, float], ...]
    height_m: float


@dataclass(frozen=True)
class MissionState:
    """A mission's state at a step.

    Attributes
    ----------
    t_us : int
        Sim time of the step, µs.
    mission : str
        Mission kind (``lift``).
    mode : str
        The mission's mode by name (``LIFT/PULL``).
    values : mapping of str to number, bool or None
        Numbers by name, unit in the name; non-finite floats are sent as None.
    points : mapping of str to (x, y, z)
        Points the mission steers to (a reference, a target), ENU, m.
    prisms : mapping of str to Prism
        Regions the mission knows (obstacles), by name.
    """

    t_us: int
    mission: str
    mode: str
    values: Mapping[str, float | int | bool | None] = field(default_factory=dict)
    points: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)
    prisms: Mapping[str, Prism] = field(default_factory=dict)

    def as_json(self) -> dict:
        """The message as a JSON object (what :data:`JSON_SCHEMA` validates)."""
        return {"version": VERSION, "schema": _TAG, "t_us": int(self.t_us), "mission": self.mission,
                "mode": self.mode, "values": {k: _finite(v) for k, v in self.values.items()},
                "points": {k: [float(c) for c in p] for k, p in self.points.items()},
                "prisms": {k: {"vertices": [[float(x), float(y)] for x, y in p.vertices],
                               "height_m": float(p.height_m)} for k, p in self.prisms.items()}}

    def encode(self) -> bytes:
        return json.dumps(self.as_json(), sort_keys=True, separators=(",", ":"), allow_nan=False).encode()

    @classmethod
    def decode(cls, data: bytes) -> MissionState:
        try:
            raw = json.loads(bytes(data))
        except (ValueError, UnicodeDecodeError) as exc:
            raise SchemaError(f"mission state message is not JSON: {exc}") from None
        if not isinstance(raw, dict) or raw.get("schema") != _TAG:
            raise SchemaError("expected a mission state message")
        if raw.get("version") != VERSION:
            raise SchemaError(f"mission state message has schema version {raw.get('version')}, expected {VERSION}")
        try:
            points = {str(k): tuple(float(c) for c in p) for k, p in raw["points"].items()}
            if any(len(p) != 3 for p in points.values()):
                raise ValueError("a point is not (x, y, z)")
            prisms = {str(k): Prism(tuple((float(x), float(y)) for x, y in p["vertices"]), float(p["height_m"]))
                      for k, p in raw["prisms"].items()}
            return cls(int(raw["t_us"]), str(raw["mission"]), str(raw["mode"]), dict(raw["values"]), points, prisms)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise SchemaError(f"malformed mission state message: {exc!r}") from None
