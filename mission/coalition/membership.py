"""Whether a mission participant is staffed: the answer of the coalition message.

A participant that drives vehicles builds a :class:`CoalitionGate` with their names,
subscribes to its key and feeds it every step's inbox::

    self.gate = CoalitionGate(("relays-0",))
    self.subscribes = {**mine, **self.gate.subscribes}
    ...
    def step(self, info, inbox):
        if self.gate.update(inbox) is not Membership.IN:
            return                      # undecided or left out: command nothing, stay disarmed
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import Enum

from bridge.schemas.coalition import COALITION_KEY, CoalitionAssignment


class Membership(Enum):
    UNDECIDED = "undecided"  # no coalition message yet
    IN = "in"  # every one of the vehicles was chosen
    OUT = "out"  # at least one was left out (or the task is infeasible)


class CoalitionGate:
    """Answers "not decided yet / in / out" for ``vehicles`` from ``mission/coalition``.

    Parameters
    ----------
    vehicles : iterable of str
        Body names the participant needs; none means it needs no particular vehicle
        (in as soon as any coalition is decided).
    key : str
        The coalition key (default ``mission/coalition``).
    """

    def __init__(self, vehicles: Iterable[str] = (), key: str = COALITION_KEY) -> None:
        self.vehicles = tuple(vehicles)
        self.key = key
        self.subscribes = {key: CoalitionAssignment.decode}
        self.assignment: CoalitionAssignment | None = None
        self.state = Membership.UNDECIDED

    def update(self, inbox) -> Membership:
        """Read this step's inbox; the first coalition message decides, later ones are ignored."""
        if self.assignment is None:
            message = inbox.latest(self.key)
            if message is not None:
                self.decide(message)
        return self.state

    def decide(self, message: CoalitionAssignment) -> Membership:
        self.assignment = message
        chosen = set(message.members)
        ok = message.feasible and all(v in chosen for v in self.vehicles)
        self.state = Membership.IN if ok else Membership.OUT
        return self.state

    def left_out(self) -> frozenset[str]:
        """The candidates not chosen (empty while undecided)."""
        if self.assignment is None:
            return frozenset()
        return frozenset(self.assignment.fleet) - frozenset(self.assignment.members)
