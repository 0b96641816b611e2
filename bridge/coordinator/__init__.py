"""The lockstep coordinator: it owns simulated time and ends a run that cannot go on.

:class:`Coordinator` (:mod:`~bridge.coordinator.loop`, the tick loop) drives a run over
:mod:`~bridge.coordinator.bus` (ticks out, dones in); :mod:`~bridge.coordinator.joins`
admits the participants, :mod:`~bridge.coordinator.collect` gathers each step's dones,
:mod:`~bridge.coordinator.grants` runs the one-hop barrier,
:mod:`~bridge.coordinator.reports` asks where everyone stands, and
:mod:`~bridge.coordinator.watchdog` detects failures (docs/bus.md).
"""

from bridge.coordinator.loop import Coordinator
from bridge.coordinator.result import CoordinatorError, RunResult

__all__ = ["Coordinator", "CoordinatorError", "RunResult"]
