"""``fmu/<participant>``: the outputs of an FMU participant after one bus step, version 1.

Published by :mod:`bridge.fmu` every step with the values its mapping table lists, in the
table's order, at the end of the step. Names are carried in the message so a subscriber
(another FMU participant, a mission, an observer) needs no copy of the table.

Binary layout (little endian)::

    u8  version   u64 t_us (the time the values hold)   u16 n
    n x (u8 name length, name UTF-8)
    n d  values (Real; Integer and Boolean outputs as float64)
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from bridge.schemas.clock import SchemaError

VERSION = 1
_HEAD = struct.Struct("<BQH")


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

    t_us: int
    names: tuple[str, ...]
    values: tuple[float, ...]

    def get(self, name: str) -> float:
        """The value of output ``name``; KeyError naming the outputs there are."""
        try:
            return self.values[self.names.index(name)]
        except ValueError:
            raise KeyError(f"no output {name!r} (it has {', '.join(self.names) or 'none'})") from None

    def encode(self) -> bytes:
        if len(self.names) != len(self.values):
            raise SchemaError(f"{len(self.names)} names for {len(self.values)} values")
        parts = [_HEAD.pack(VERSION, self.t_us, len(self.names))]
        for name in self.names:
            raw = name.encode()
            if len(raw) > 255:
                raise SchemaError(f"output name {name[:20]!r}... longer than 255 bytes")
            parts.append(bytes((len(raw),)) + raw)
        parts.append(struct.pack(f"<{len(self.values)}d", *self.values))
        return b"".join(parts)

    @classmethod
    def decode(cls, data: bytes) -> FmuOutputs:
        if len(data) < _HEAD.size:
            raise SchemaError(f"fmu outputs message of {len(data)} bytes")
        version, t_us, n = _HEAD.unpack_from(data)
        if version != VERSION:
            raise SchemaError(f"fmu outputs have schema version {version}, expected {VERSION}")
        names, at = [], _HEAD.size
        try:
            for _ in range(n):
                size = data[at]
                names.append(data[at + 1:at + 1 + size].decode())
                at += 1 + size
            values = struct.unpack_from(f"<{n}d", data, at)
        except (IndexError, struct.error, UnicodeDecodeError) as exc:
            raise SchemaError(f"malformed fmu outputs message: {exc}") from None
        if at + 8 * n != len(data):
            raise SchemaError(f"fmu outputs message of {len(data)} bytes, expected {at + 8 * n}")
        return cls(t_us, tuple(names), tuple(values))
