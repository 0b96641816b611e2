"""A scripted planner for tests of the full mission's phases: it publishes the
RoleAssignment revisions it is given, each at its time (the roles part's planner derives
them from the fleet; these tests exercise what happens after)."""

from __future__ import annotations

from dataclasses import dataclass

from bridge.params import param
from bridge.schemas.team import ROLES_KEY, Role, RoleAssignment


@dataclass(frozen=True)
class Revision:
    at_s: float = param(0.0, ge=0)
    roles: dict = param(default_factory=dict, doc="role name -> {kind, vehicle, params}")
    lost: dict = param(default_factory=dict)
    feasible: bool = param(True)
    reason: str = param("initial plan")


@dataclass(frozen=True)
class Params:
    fleet: tuple[str, ...] = param(ref="body")
    revisions: tuple[Revision, ...] = param(())


class Script:
    publishes = (ROLES_KEY,)
    subscribes = ()

    def __init__(self, context) -> None:
        self.context, self.sent = context, 0

    def step(self, info, inbox) -> None:
        p = self.context.params
        for number, r in enumerate(p.revisions):
            if number == self.sent and info.t_s >= r.at_s - 1e-9:
                roles = tuple(Role(name, v["kind"], v["vehicle"], dict(v.get("params", {})))
                              for name, v in sorted(r.roles.items())) if r.feasible else ()
                members = tuple(dict.fromkeys(role.vehicle for role in roles))
                message = RoleAssignment(number, info.t_s, "test", p.fleet, dict(r.lost), members, r.feasible,
                                         r.reason, roles)
                self.context.publish(ROLES_KEY, message.encode())
                self.sent += 1


def create(context) -> Script:
    return Script(context)
