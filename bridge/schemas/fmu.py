"""``fmu/<participant>``: the outputs of an FMU participant after one bus step, version 1.

Published by :mod:`bridge.fmu` every step with the values its mapping table lists, in the
table's order, at the end of the step. Names are carried in the message so a subscriber
(another FMU participant, a mission, an observer) needs no copy of the table.

Binary layout (little endian), declared by the fields of :class:`FmuOutputs` (bridge.schemas.codec)::

    u8  version   u64 t_us (the time the values hold)   u16 n
    n x (u8 name length, name UTF-8)
    n d  values (Real; Integer and Boolean outputs as float64)
"""

from __future__ import annotations

from dataclasses import dataclass

from bridge.schemas.codec import U64, Array, TextList, payload, wire

VERSION = 1


@payload(VERSION, what="fmu outputs")
@dataclass(frozen=True)
class FmuOutputs:
    """Named output values of an FMU at ``t_us``.

    Attributes
    ----------
    t_us : int
        Simulated time the values hold, µs.
    names : tuple of str
        FMU variable names, in the mapping table's order.
    values : tuple of float
        Their values (units as the FMU's modelDescription declares them).
    """

    t_us: int = wire(U64)
    names: tuple[str, ...] = wire(TextList("output name"))
    values: tuple[float, ...] = wire(Array("<f8", ("names",), as_type=tuple))

    def get(self, name: str) -> float:
        """The value of output ``name``; KeyError naming the outputs there are."""
        try:
            return self.values[self.names.index(name)]
        except ValueError:
            raise KeyError(f"no output {name!r} (it has {', '.join(self.names) or 'none'})") from None
