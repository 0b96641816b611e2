"""``hook/<quad>``: what hangs on a quadrotor's empty-fitted cargo hook, version 1.

A quadrotor fitted with a hook and no load (its ``hook`` table, vehicles.hook) publishes
one :class:`HookReport` each bus step, beside its ``state/<quad>``: which body of the
scenario its cable-suspended load is (empty before the first grab) and that load's state.
A rover reads it to know it was hooked and where the cable holds it
(vehicles.rover_carried); ``state/<quad>`` keeps its fixed layout, so the vehicles that
carry a load from the start (``load`` table, ``carried_by``) publish exactly what they did.

The body stays named after a release, with the load Detached, until the hook grabs
another: the rover sees itself set down and at rest, and becomes free. JSON bytes, like
:mod:`bridge.schemas.team`, with the schema ``version`` and a ``schema`` tag.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from bridge.schemas.clock import SchemaError
from bridge.schemas.keys import hook_key

__all__ = ["HOOK_VERSION", "JSON_SCHEMA", "HookReport", "hook_key"]
HOOK_VERSION = 1
_TAG = "hook"
_VECTOR = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
JSON_SCHEMA: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "skyground.HookReport",
    "description": "the body on a quadrotor's cargo hook and its load state (key hook/<quad>)",
    "type": "object",
    "properties": {"t_us": {"type": "integer"}, "body": {"type": "string"}, "load_mode": {"type": "integer"},
                   "load_position": _VECTOR, "load_velocity": _VECTOR},
    "required": ["t_us", "body", "load_mode", "load_position", "load_velocity"],
    "additionalProperties": False,
}


@dataclass(frozen=True, eq=False)
class HookReport:
    """The body a quadrotor's hook holds (or last held) and its load state at ``t_us``.

    Attributes
    ----------
    t_us : int
        Simulated time the report holds for, us (the ``state/<quad>`` of the same step).
    body : str
        The body the load is; "" while the hook has caught nothing yet.
    load_mode : int
        ``vehicles.load.LoadMode`` of the load (-1 Detached: released, or nothing caught).
    load_position, load_velocity : ndarray
        The load's centre, m, and velocity, m/s, ENU, shape (3,); with ``body`` "" the
        empty row's, parked on the ground below the vehicle's start (no body's).
    """

    t_us: int
    body: str
    load_mode: int
    load_position: np.ndarray
    load_velocity: np.ndarray

    def encode(self) -> bytes:
        return json.dumps({"version": HOOK_VERSION, "schema": _TAG, "t_us": int(self.t_us), "body": self.body,
                           "load_mode": int(self.load_mode),
                           "load_position": [float(v) for v in self.load_position],
                           "load_velocity": [float(v) for v in self.load_velocity]},
                          separators=(",", ":")).encode()

    @classmethod
    def decode(cls, data: bytes) -> HookReport:
        try:
            raw = json.loads(bytes(data))
        except (UnicodeDecodeError, ValueError) as exc:
            raise SchemaError(f"hook message is not JSON: {exc}") from None
        if not isinstance(raw, dict) or raw.get("schema") != _TAG:
            raise SchemaError("expected a hook message")
        if raw.get("version") != HOOK_VERSION:
            raise SchemaError(f"hook message has schema version {raw.get('version')}, expected {HOOK_VERSION}")
        try:
            position = np.array(raw["load_position"], dtype=float).reshape(3)
            velocity = np.array(raw["load_velocity"], dtype=float).reshape(3)
            return cls(int(raw["t_us"]), str(raw["body"]), int(raw["load_mode"]), position, velocity)
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemaError(f"malformed hook message: {exc!r}") from None
