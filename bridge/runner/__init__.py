"""A participant process: join the bus, follow the clock, report, exit.

Started by the launcher as ``python -m bridge.runner`` with its :class:`RunnerConfig` as
JSON on standard input, or by hand on another host with ``--config FILE``
(docs/multihost.md). :mod:`~bridge.runner.process` runs it: :mod:`~bridge.runner.link`
declares its end of the clock and joins, then :mod:`~bridge.runner.tick_loop` or
:mod:`~bridge.runner.one_hop_loop` steps it until the stop tick, both through the one
step tail of :mod:`~bridge.runner.step`.
"""

from bridge.runner.config import BadParameters, RunAborted, RunnerConfig
from bridge.runner.faults import Deafness, Faults

__all__ = ["BadParameters", "Deafness", "Faults", "RunAborted", "RunnerConfig"]
