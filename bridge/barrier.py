"""How the steps of a run are started: the barrier modes, named once (docs/bus.md).

The scenario's ``bus.barrier``, :class:`bridge.runner.RunnerConfig`, the coordinator and
``summary.json``'s ``barrier.mode`` all use these names. A scenario chooses ``"auto"`` (the
one-hop barrier where it can work, ticks otherwise) or ``"tick"``; :func:`barrier_mode`
resolves the choice for a run.
"""

from __future__ import annotations

from enum import StrEnum
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from bridge.scenario import Scenario


class BarrierMode(StrEnum):
    """How a run was stepped (``summary.json`` ``barrier.mode``)."""

    TICK = "tick"  # every step waits for the coordinator's tick
    ONE_HOP = "one-hop"  # participants also start a granted step on each other's dones
    IN_PROCESS = "in-process"  # no bus: bridge.local_bus steps everyone in one process


AUTO = "auto"
SCENARIO_CHOICES = (AUTO, BarrierMode.TICK.value)  # what bus.barrier accepts

# Every participant reads every other's done under the one-hop barrier: n(n-1) messages a
# step instead of n. `skyground bench bus` (no-op participants, best-of ratio to the raw
# tick/ack loop): 1.84 at 2, 0.997 at 3, 0.69 at 4, 0.36 at 8 participants.
ONE_HOP_MAX_PARTICIPANTS = 3


def barrier_mode(scenario: Scenario) -> BarrierMode:
    """The mode a multi-process run of ``scenario`` uses.

    The one-hop barrier only with ``bus.barrier = "auto"``, at most
    :data:`ONE_HOP_MAX_PARTICIPANTS`, no ``rtf`` pacing (a grant lets participants run
    ahead of the wall clock), and no external participant (processes on other hosts in
    peer mode reach the coordinator but not each other's loopback endpoints).
    """
    one_hop = (
        scenario.barrier == AUTO
        and len(scenario.participants) <= ONE_HOP_MAX_PARTICIPANTS
        and scenario.rtf == 0
        and not any(p.external for p in scenario.participants)
    )
    return BarrierMode.ONE_HOP if one_hop else BarrierMode.TICK
