"""``mission/coalition``: the coalition a planner chose for a task (Chapter 5).

One definition per topic, like the other schemas (docs/architecture.md, "Keys"). JSON bytes (the
message is sent once, at t = 0, so size and speed do not matter and it stays readable
to a zenoh observer), with the schema ``version`` and a ``schema`` tag so a message
decoded with the wrong schema fails loudly.

=====================  ============================  ===========================
key                    payload                       publisher
=====================  ============================  ===========================
``mission/coalition``  :class:`CoalitionAssignment`  mission.coalition.planner
=====================  ============================  ===========================
"""

from __future__ import annotations

import json
from dataclasses import dataclass

from bridge.schemas.clock import SchemaError
from bridge.schemas.keys import COALITION_KEY  # built with every other key

__all__ = ["COALITION_KEY", "JSON_SCHEMA", "VERSION", "CoalitionAssignment"]
VERSION = 1
_TAG = "coalition"

_NAMES = {"type": "array", "items": {"type": "string"}}
JSON_SCHEMA: dict = {  # of the decoded assignment's fields (what the recording and live view show)
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "skyground.CoalitionAssignment",
    "description": "the team chosen for a task, Chapter 5 (key mission/coalition)",
    "type": "object",
    "properties": {"task": {"type": "string"}, "fleet": _NAMES, "members": _NAMES, "feasible": {"type": "boolean"},
                   "surplus": {"type": ["number", "null"]}, "heterogeneity": {"type": ["number", "null"]}},
    "required": ["task", "fleet", "members", "feasible", "surplus", "heterogeneity"],
    "additionalProperties": False,
}


@dataclass(frozen=True)
class CoalitionAssignment:
    """The team chosen for a task.

    Attributes
    ----------
    task : str
        Name of the task.
    fleet : tuple of str
        Every candidate vehicle (body name) the planner chose from.
    members : tuple of str
        The chosen vehicles, in the order they joined (empty when ``feasible`` is False).
    feasible : bool
        False when no coalition can execute the task (Proposition 5.2).
    surplus : float
        Coalition weight w of Sec. 5.4, dimensionless.
    heterogeneity : float
        H (5.21), natural log, dimensionless.
    """

    task: str
    fleet: tuple[str, ...]
    members: tuple[str, ...]
    feasible: bool = True
    surplus: float = 0.0
    heterogeneity: float = 0.0

    def encode(self) -> bytes:
        return json.dumps({"version": VERSION, "schema": _TAG, "task": self.task, "fleet": list(self.fleet),
                           "members": list(self.members), "feasible": self.feasible,
                           "surplus": self.surplus, "heterogeneity": self.heterogeneity},
                          sort_keys=True, separators=(",", ":")).encode()

    @classmethod
    def decode(cls, data: bytes) -> CoalitionAssignment:
        try:
            raw = json.loads(bytes(data))
        except (ValueError, UnicodeDecodeError) as exc:
            raise SchemaError(f"coalition message is not JSON: {exc}") from None
        if not isinstance(raw, dict) or raw.get("schema") != _TAG:
            raise SchemaError("expected a coalition message")
        if raw.get("version") != VERSION:
            raise SchemaError(f"coalition message has schema version {raw.get('version')}, expected {VERSION}")
        try:
            out = cls(str(raw["task"]), tuple(map(str, raw["fleet"])), tuple(map(str, raw["members"])),
                      bool(raw["feasible"]), float(raw["surplus"]), float(raw["heterogeneity"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemaError(f"malformed coalition message: {exc!r}") from None
        if not set(out.members) <= set(out.fleet):
            raise SchemaError("coalition message names members outside its fleet")
        return out
