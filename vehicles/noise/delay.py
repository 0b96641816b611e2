"""Delay lines in integer steps: command latency (setpoint to FCU) and mocap latency.

A delay of L steps returns, at every push, the item pushed L pushes earlier. Before L items
have been pushed it returns the first one (a stream that starts late holds its first value),
so the output is defined from the first step. Time is integer: a latency in microseconds
must be a whole number of the steps it is applied at (:func:`delay_steps`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from bridge.params import param


def delay_steps(latency_us: int, step_us: int) -> int:
    """``latency_us / step_us`` as an integer; a latency that is not a multiple is refused.

    Raises
    ------
    ValueError
        If ``step_us <= 0``, ``latency_us < 0`` or ``step_us`` does not divide ``latency_us``.
    """
    if step_us <= 0 or latency_us < 0:
        raise ValueError(f"need step_us > 0 and latency_us >= 0, got {step_us}, {latency_us}")
    if latency_us % step_us:
        raise ValueError(f"latency {latency_us} us is not a multiple of the {step_us} us step")
    return latency_us // step_us


@dataclasses.dataclass(frozen=True)
class DelayLine:
    """A fixed delay of ``length`` steps over any values (arrays, setpoint dataclasses).

    Attributes
    ----------
    length : int
        L, steps, >= 0; 0 passes every item straight through.
    items : tuple
        The last L items pushed, oldest first (shorter during warm-up).
    """

    length: int
    items: tuple = ()

    def __post_init__(self) -> None:
        if self.length < 0:
            raise ValueError(f"length must be >= 0, got {self.length}")

    def push(self, item: Any) -> tuple[DelayLine, Any]:
        """Push ``item``; return the new line and the item from L pushes ago (the first during warm-up)."""
        if self.length == 0:
            return self, item
        items = self.items + (item,)
        if len(items) <= self.length:
            return DelayLine(self.length, items), items[0]
        return DelayLine(self.length, items[1:]), items[0]


@dataclasses.dataclass(frozen=True)
class CommandLatencyParams:
    """Setpoint-to-FCU latency (the radio link and the FCU's input queue).

    Attributes
    ----------
    latency_us : int
        Delay between a setpoint leaving the mission and the attitude loop acting on it,
        µs; a multiple of the step it is applied at (a physics substep or a bus step).
    """

    latency_us: int = param(0, unit="us", ge=0, doc="setpoint-to-FCU latency (0: none)")

    @property
    def enabled(self) -> bool:
        return self.latency_us > 0

    def line(self, step_us: int) -> DelayLine:
        """An empty delay line for commands applied every ``step_us`` µs."""
        return DelayLine(delay_steps(self.latency_us, step_us))
