"""Parameters written for a role, filled from the planner's roles at run time.

A scenario writes the parameters of a phase's participant (``mission.team.role_taker``)
without naming vehicles; a string that is one template expression in braces is replaced
by a value of the current :class:`bridge.schemas.team.RoleAssignment`:

=================================  ==================================================
``"{role}"``                       the vehicle holding the taker's own role
``"{relay-2}"``, ``"{sensor}"``    the vehicle holding the role of that name
``"{role.system_id}"``             that vehicle's MAVLink system id (an integer)
``"{role.max_total_thrust_n}"``    a quadrotor's 4 f_max, N (what its normalised thrust
                                   setpoint is scaled by: a stronger rotor, a larger one)
``"{lifter.params.drop}"``         a parameter of that role (any JSON value; dotted
                                   names go into nested tables, numbers into lists:
                                   ``"{role.params.drop.0}"`` is its first item)
``"{kind:relay}"``                 the vehicles of every role of that kind, in the
                                   assignment's order (a list)
``"{kind:relay.system_id}"``       their system ids (a list; any vehicle fact likewise)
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
from mission.team.fleet import FACTS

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
    path: tuple[str, ...]  # () the vehicle, (fact,) of mission.team.fleet.FACTS, ("params", ...)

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
        if path and not (path == ("vehicle",) or (len(path) == 1 and path[0] in FACTS)
                         or (path[0] == "params" and len(path) > 1)):
            raise TemplateError(f"{text!r}: after the role comes .vehicle, .params.<name> or one of "
                                f"{', '.join('.' + f for f in FACTS)}")
        if match["kind"] and path[:1] == ("params",):
            raise TemplateError(f"{text!r}: a kind gives vehicles or their facts, not role parameters")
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
    facts : mapping of str to mapping
        Body -> its facts (:func:`mission.team.fleet.vehicle_facts`).
    """

    def __init__(self, assignment: RoleAssignment, own: str, facts: Mapping[str, Mapping[str, Any]]) -> None:
        self.roles = {r.name: r for r in assignment.roles}
        self.assignment, self.own, self.facts = assignment, own, facts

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

    def _fact(self, vehicle: str, fact: str, text: str) -> Any:
        value = self.facts.get(vehicle, {}).get(fact)
        if value is None:
            raise TemplateError(f"{text!r}: vehicle {vehicle!r} has no {FACTS[fact]} in the scenario")
        return value

    def _value(self, e: Expression, text: str) -> Any:
        if e.kind:
            vehicles = [r.vehicle for r in self.assignment.of_kind(e.kind)]
            if e.path in ((), ("vehicle",)):
                return vehicles
            return [self._fact(v, e.path[0], text) for v in vehicles]
        name = self.own if e.role == OWN_ROLE else e.role
        role = self.roles.get(name)
        if role is None:
            raise TemplateError(f"{text!r}: revision {self.assignment.revision} has no role {name!r}")
        if e.path in ((), ("vehicle",)):
            return role.vehicle
        if e.path[0] in FACTS:
            return self._fact(role.vehicle, e.path[0], text)
        value: Any = role.params
        for step, part in enumerate(e.path[1:]):
            where = ".".join(e.path[1:step + 2])
            if isinstance(value, list) and part.isdigit():
                if int(part) >= len(value):
                    raise TemplateError(f"{text!r}: role {name!r} parameter {where!r}: the list has {len(value)} items")
                value = value[int(part)]
            elif isinstance(value, Mapping) and part in value:
                value = value[part]
            else:
                have = sorted(value) if isinstance(value, Mapping) else []
                raise TemplateError(f"{text!r}: role {name!r} has no parameter {where!r} (it has {have})")
        return value
