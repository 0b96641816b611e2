"""``mission/coalition/roles`` and ``mission/<p>/phase``: a team's roles and its phases.

A chained mission (docs/full-mission.md) is decided by the coalition planner and flown by
one process per phase. The planner publishes a :class:`RoleAssignment` at t = 0 and again
at every re-plan (``revision`` counts them); a phase's participant publishes a
:class:`PhaseEvent` when it starts, finishes or fails, and the next phase waits for it.
JSON bytes, like :mod:`bridge.schemas.coalition` (a few messages per run, readable to a
zenoh observer), with the schema ``version`` and a ``schema`` tag.

==============================  ====================  ==============================
key                             payload               publisher
==============================  ====================  ==============================
``mission/coalition/roles``     :class:`RoleAssignment`  the coalition planner
``mission/<p>/phase``           :class:`PhaseEvent`      the participant ``p`` of a phase
==============================  ====================  ==============================
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from bridge.schemas.clock import SchemaError
from bridge.schemas.keys import ROLES_KEY, phase_key  # built with every other key

__all__ = ["EVENTS", "JSON_SCHEMA_PHASE", "JSON_SCHEMA_ROLES", "PHASE_VERSION", "ROLES_KEY", "ROLES_VERSION",
           "PhaseEvent", "Role", "RoleAssignment", "phase_key"]
ROLES_VERSION = 1
PHASE_VERSION = 1
_ROLES_TAG = "roles"
_PHASE_TAG = "phase"
EVENTS = ("started", "done", "failed")

_NAMES = {"type": "array", "items": {"type": "string"}}
_ROLE = {"type": "object", "properties": {"name": {"type": "string"}, "kind": {"type": "string"},
                                          "vehicle": {"type": "string"}, "params": {"type": "object"}},
         "required": ["name", "kind", "vehicle", "params"], "additionalProperties": False}
JSON_SCHEMA_ROLES: dict = {  # of the decoded assignment's fields (what the recording and live view show)
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "skyground.RoleAssignment",
    "description": "the team's roles, one revision of the plan (key mission/coalition/roles)",
    "type": "object",
    "properties": {"revision": {"type": "integer"}, "t_s": {"type": "number"}, "task": {"type": "string"},
                   "fleet": _NAMES, "lost": {"type": "object", "additionalProperties": {"type": "string"}},
                   "members": _NAMES, "feasible": {"type": "boolean"}, "reason": {"type": "string"},
                   "roles": {"type": "array", "items": _ROLE}},
    "required": ["revision", "t_s", "task", "fleet", "lost", "members", "feasible", "reason", "roles"],
    "additionalProperties": False,
}
JSON_SCHEMA_PHASE: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "skyground.PhaseEvent",
    "description": "a phase of a chained mission started, finished or failed (key mission/<p>/phase)",
    "type": "object",
    "properties": {"phase": {"type": "string"}, "event": {"enum": list(EVENTS)}, "t_s": {"type": "number"},
                   "detail": {"type": "object"}},
    "required": ["phase", "event", "t_s", "detail"],
    "additionalProperties": False,
}


def _dumps(raw: dict) -> bytes:
    return json.dumps(raw, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def _loads(data: bytes, tag: str, version: int, what: str) -> dict:
    try:
        raw = json.loads(bytes(data))
    except (ValueError, UnicodeDecodeError) as exc:
        raise SchemaError(f"{what} message is not JSON: {exc}") from None
    if not isinstance(raw, dict) or raw.get("schema") != tag:
        raise SchemaError(f"expected a {what} message")
    if raw.get("version") != version:
        raise SchemaError(f"{what} message has schema version {raw.get('version')}, expected {version}")
    return raw


@dataclass(frozen=True)
class Role:
    """One member's job in the team.

    Attributes
    ----------
    name : str
        The role's name in the task, unique in the assignment (``lifter``, ``relay-1``,
        ``mule``, ``sensor``).
    kind : str
        What the role does (``lift``, ``relay``, ``mule``, ``sensor``); the participant of
        a phase looks its vehicles up by kind.
    vehicle : str
        The body name of the member that holds it.
    params : dict
        The role's parameters (JSON values: a drop point, a reference, a data size, ...).
    """

    name: str
    kind: str
    vehicle: str
    params: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"name": self.name, "kind": self.kind, "vehicle": self.vehicle, "params": self.params}


@dataclass(frozen=True)
class RoleAssignment:
    """One revision of the team's plan: the coalition and each member's role.

    Attributes
    ----------
    revision : int
        0 for the first plan, one more at each re-plan.
    t_s : float
        Bus time of the decision, s.
    task : str
        Name of the task.
    fleet : tuple of str
        Every vehicle the planner knows (lost ones included).
    lost : dict
        Vehicle -> why the planner no longer counts on it (``"battery failsafe: landed"``).
    members : tuple of str
        The coalition (empty when ``feasible`` is False).
    feasible : bool
        False when no coalition of the vehicles left can execute the task (Proposition 5.2).
    reason : str
        Why this revision was made (``"initial plan"``, ``"relays-1 lost: ..."``) and, when
        infeasible, why no coalition can.
    roles : tuple of Role
        One per role of the task (empty when infeasible).
    """

    revision: int
    t_s: float
    task: str
    fleet: tuple[str, ...]
    lost: dict
    members: tuple[str, ...]
    feasible: bool
    reason: str
    roles: tuple[Role, ...] = ()

    def of_kind(self, kind: str) -> tuple[Role, ...]:
        """The roles of ``kind``, in the assignment's order."""
        return tuple(r for r in self.roles if r.kind == kind)

    def role_of(self, vehicle: str) -> Role | None:
        """The role ``vehicle`` holds, or None."""
        return next((r for r in self.roles if r.vehicle == vehicle), None)

    def encode(self) -> bytes:
        return _dumps({"version": ROLES_VERSION, "schema": _ROLES_TAG, "revision": self.revision,
                       "t_s": self.t_s, "task": self.task, "fleet": list(self.fleet), "lost": dict(self.lost),
                       "members": list(self.members), "feasible": self.feasible, "reason": self.reason,
                       "roles": [r.to_json() for r in self.roles]})

    @classmethod
    def decode(cls, data: bytes) -> RoleAssignment:
        raw = _loads(data, _ROLES_TAG, ROLES_VERSION, "roles")
        try:
            roles = tuple(Role(str(r["name"]), str(r["kind"]), str(r["vehicle"]), dict(r["params"]))
                          for r in raw["roles"])
            out = cls(int(raw["revision"]), float(raw["t_s"]), str(raw["task"]), tuple(map(str, raw["fleet"])),
                      {str(k): str(v) for k, v in dict(raw["lost"]).items()}, tuple(map(str, raw["members"])),
                      bool(raw["feasible"]), str(raw["reason"]), roles)
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemaError(f"malformed roles message: {exc!r}") from None
        if not set(out.members) <= set(out.fleet) or not {r.vehicle for r in roles} <= set(out.members):
            raise SchemaError("roles message names vehicles outside its fleet or coalition")
        if len({r.name for r in roles}) != len(roles):
            raise SchemaError("roles message names a role twice")
        return out


@dataclass(frozen=True)
class PhaseEvent:
    """A phase of a chained mission started, finished or failed.

    Attributes
    ----------
    phase : str
        The phase (``lift``, ``relay``, ``mule``).
    event : str
        One of :data:`EVENTS`.
    t_s : float
        Bus time of the event, s.
    detail : dict
        What the next phase needs or the summary reports (JSON values: where the load was
        placed, the bytes uploaded, why it failed).
    """

    phase: str
    event: str
    t_s: float
    detail: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.event not in EVENTS:
            raise ValueError(f"phase event must be one of {EVENTS}, not {self.event!r}")

    def encode(self) -> bytes:
        return _dumps({"version": PHASE_VERSION, "schema": _PHASE_TAG, "phase": self.phase, "event": self.event,
                       "t_s": self.t_s, "detail": dict(self.detail)})

    @classmethod
    def decode(cls, data: bytes) -> PhaseEvent:
        raw = _loads(data, _PHASE_TAG, PHASE_VERSION, "phase")
        try:
            return cls(str(raw["phase"]), str(raw["event"]), float(raw["t_s"]), dict(raw["detail"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemaError(f"malformed phase message: {exc!r}") from None
