"""Parameters written for a role, filled from the planner's roles at run time.

A scenario writes the parameters of a phase's participant (``mission.team.role_taker``)
without naming vehicles; a string that is one template expression in braces is replaced
by a value of the current :class:`bridge.schemas.team.RoleAssignment`:

=================================  ==================================================
``"{role}"``                       the vehicle holding the taker's own role
``"{relay-2}"``, ``"{sensor}"``    the vehicle holding the role of that name
``"{role.system_id}"``             that vehicle's MAVLink system id (an integer)
``"{sensor.params.drop_xy}"``      a parameter of that role (any JSON value; dotted
                                   names go into nested tables)
``"{kind:relay}"``                 the vehicles of every role of that kind, in the
                                   assignment's order (a list)
``"{kind:relay.system_id}"``       their system ids (a list)
=================================  ==================================================

Only whole strings are replaced (``"at {role}"`` stays as written), so a value keeps its
type: a system id is an integer, a drop point a list. Templates are filled inside lists
and tables at any depth; keys are never templates. That is the whole language: the
scenario stays readable and a mistake is named before step 0 (:func:`check_templates`)
or, for a role or role parameter the planner did not send, when the role arrives.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from bridge.schemas.team import RoleAssignment

OWN_ROLE = "role"
_EXPRESSION = re.compile(r"^\{(?:kind:(?P<kind>[a-z]+)|(?P<role>[A-Za-z0-9_-]+))"
                         r"(?P<path>(?:\.[A-Za-z0-9_-]+)*)\}$")


class TemplateError(ValueError):
    """A template that cannot be filled from the assignment, with the reason."""


@dataclass(frozen=True)
class Expression:
    """One parsed template: whose vehicle(s) and what of them."""

    role: str  # a role name, OWN_ROLE, or "" for a kind
    kind: str  # a role kind, or ""
    path: tuple[str, ...]  # () the vehicle, ("system_id",), ("params", ...)

    @classmethod
    def parse(cls, text: str) -> Expression | None:
        """The expression of ``text``, None when ``text`` is no template; raises
        :class:`TemplateError` for a template that asks for what no role has."""
        match = _EXPRESSION.match(text)
        if match is None:
            if text.startswith("{") and text.endswith("}"):
                raise TemplateError(f"{text!r} is not a template (docs/full-mission.md, Templates)")
            return None
        path = tuple(p for p in match["path"].split(".") if p)
        if path and not (path == ("system_id",) or (path[0] == "params" and len(path) > 1)
                         or path == ("vehicle",)):
            raise TemplateError(f"{text!r}: after the role comes .vehicle, .system_id or .params.<name>")
        if match["kind"] and path[:1] == ("params",):
            raise TemplateError(f"{text!r}: a kind gives vehicles or system ids, not role parameters")
        return cls(match["role"] or "", match["kind"] or "", path)


def templates_in(value: Any) -> list[Expression]:
    """Every template expression in ``value`` (checked as :meth:`Expression.parse` checks)."""
    if isinstance(value, str):
        found = Expression.parse(value)
        return [] if found is None else [found]
    if isinstance(value, Mapping):
        return [e for v in value.values() for e in templates_in(v)]
    if isinstance(value, (list, tuple)):
        return [e for v in value for e in templates_in(v)]
    return []


def check_templates(value: Any) -> None:
    """Raise :class:`TemplateError` for the first malformed template in ``value``."""
    templates_in(value)


class Filler:
    """Fills templates from one assignment, for the taker of role ``own``.

    Parameters
    ----------
    assignment : RoleAssignment
        The revision the parameters are filled from.
    own : str
        The role name ``{role}`` stands for.
    system_ids : mapping of str to int
        Body -> MAVLink system id (:func:`mission.team.fleet.system_ids`).
    """

    def __init__(self, assignment: RoleAssignment, own: str, system_ids: Mapping[str, int]) -> None:
        self.roles = {r.name: r for r in assignment.roles}
        self.assignment, self.own, self.system_ids = assignment, own, system_ids

    def fill(self, value: Any) -> Any:
        """``value`` with every template replaced (module docstring)."""
        if isinstance(value, str):
            expression = Expression.parse(value)
            return value if expression is None else self._value(expression, value)
        if isinstance(value, Mapping):
            return {k: self.fill(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [self.fill(v) for v in value]
        return value

    def _system_id(self, vehicle: str, text: str) -> int:
        if vehicle not in self.system_ids:
            raise TemplateError(f"{text!r}: vehicle {vehicle!r} has no MAVLink system id in the scenario")
        return self.system_ids[vehicle]

    def _value(self, e: Expression, text: str) -> Any:
        if e.kind:
            vehicles = [r.vehicle for r in self.assignment.of_kind(e.kind)]
            return [self._system_id(v, text) for v in vehicles] if e.path else vehicles
        name = self.own if e.role == OWN_ROLE else e.role
        role = self.roles.get(name)
        if role is None:
            raise TemplateError(f"{text!r}: revision {self.assignment.revision} has no role {name!r}")
        if e.path in ((), ("vehicle",)):
            return role.vehicle
        if e.path == ("system_id",):
            return self._system_id(role.vehicle, text)
        value: Any = role.params
        for step, part in enumerate(e.path[1:]):
            if not isinstance(value, Mapping) or part not in value:
                have = sorted(value) if isinstance(value, Mapping) else []
                where = ".".join(e.path[1:step + 2])
                raise TemplateError(f"{text!r}: role {name!r} has no parameter {where!r} (it has {have})")
            value = value[part]
        return value
