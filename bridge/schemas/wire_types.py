"""Wire types of payload items (bridge.schemas.codec): how one value sits in the bytes.

A fixed-size item has a ``struct`` ``code`` and ``width`` (how many ``struct`` values it
takes); :meth:`Item.get` gives them from the object, :meth:`Item.put` stores the decoded
value by name. A variable-size item (``code`` None) writes its own bytes with
:meth:`Item.encode` and reads them from a :class:`Cursor` with :meth:`Item.read`. Sizes
that other items depend on (list counts, array shapes) are read before those items, so
decoding needs no look-ahead. Byte order is little-endian throughout. Arrays and nested
records are in :mod:`bridge.schemas.wire_arrays`.
"""

from __future__ import annotations

import copy
import operator
import socket
import struct
from collections.abc import Callable



class SchemaError(ValueError):
    """A payload that is not a valid message of this schema version."""


class Cursor:
    """Sequential reader of one message that turns every short buffer into SchemaError."""

    def __init__(self, data: bytes, what: str) -> None:
        # bytes as given (struct, numpy and slices read them without a copy); a view copied once
        self.data = self.view = data if isinstance(data, bytes) else bytes(data)
        self.offset, self.what = 0, what

    def unpack(self, layout: struct.Struct) -> tuple:
        try:
            values = layout.unpack_from(self.view, self.offset)
        except struct.error as exc:
            raise SchemaError(f"truncated {self.what} message: {exc}") from None
        self.offset += layout.size
        return values

    def raw(self, n: int) -> bytes:
        if self.offset + n > len(self.view):
            raise SchemaError(f"truncated {self.what} message: {n} bytes missing at byte {self.offset}")
        out = bytes(self.view[self.offset:self.offset + n])
        self.offset += n
        return out

    def rest(self) -> bytes:
        return self.raw(len(self.view) - self.offset)

    def end(self) -> None:
        if self.offset != len(self.view):
            raise SchemaError(f"{len(self.view) - self.offset} stray bytes after {self.what} message")


class Item:
    """One wire item; :meth:`bind` gives the copy that belongs to one named field."""

    code: str | None = None
    width = 1
    name = ""

    def bind(self, name: str) -> Item:
        bound = copy.copy(self)
        bound.name = name
        return bound

    def get(self, obj: object):
        return getattr(obj, self.name)

    def put(self, values: dict, raw) -> None:
        values[self.name] = raw

    def encode(self, obj: object) -> bytes:
        raise NotImplementedError

    def read(self, cursor: Cursor, values: dict) -> None:
        raise NotImplementedError


class Scalar(Item):
    """A fixed-size value, ``struct`` code ``code``; ``to_wire``/``from_wire`` convert it."""

    def __init__(self, code: str, to_wire: Callable | None = None, from_wire: Callable | None = None) -> None:
        self.code, self.to_wire, self.from_wire = code, to_wire, from_wire

    def get(self, obj: object):
        value = getattr(obj, self.name)
        return value if self.to_wire is None else self.to_wire(value)

    def bind(self, name: str) -> Item:
        bound = super().bind(name)
        if self.to_wire is None:
            bound.get = operator.attrgetter(name)
        return bound

    def put(self, values: dict, raw) -> None:
        values[self.name] = raw if self.from_wire is None else self.from_wire(raw)


U8, U16, U32, U64 = Scalar("B"), Scalar("H"), Scalar("I"), Scalar("Q")
I8, F32, F64 = Scalar("b"), Scalar("f"), Scalar("d")
BOOL = Scalar("?")  # one byte, 0 or 1


def Enum(enum: type, label: str, code: str = "B") -> Scalar:  # noqa: N802 (reads as a type)
    """An IntEnum member as its integer; an unknown value is a SchemaError naming ``label``."""
    def from_wire(raw: int):
        try:
            return enum(raw)
        except ValueError:
            raise SchemaError(f"unknown {label} {raw}") from None
    return Scalar(code, int, from_wire)


def _ipv4_to_wire(host: str) -> bytes:
    try:
        return socket.inet_aton(host)
    except OSError as exc:
        raise SchemaError(f"cannot encode {host!r} as an IPv4 address: {exc}") from None


IPv4 = Scalar("4s", _ipv4_to_wire, socket.inet_ntoa)


class Flags(Item):
    """A u8 packing bools by bit: ``Flags(armed=1, on_ground=2)`` (a class attribute, not a field).

    Encoding reads each name from the object (a :data:`BIT` field or a property); decoding
    stores each bit under its name, so another item may depend on it (``Array(present=...)``).
    """

    code = "B"

    def __init__(self, **bits: int) -> None:
        self.bits = tuple(bits.items())

    def get(self, obj: object) -> int:
        return sum(bit for name, bit in self.bits if getattr(obj, name))

    def put(self, values: dict, raw: int) -> None:
        for name, bit in self.bits:
            values[name] = bool(raw & bit)

    def __get__(self, obj: object, owner: type | None = None):
        return self if obj is None else self.get(obj)


class Bit(Item):
    """A bool field carried as one bit of a :class:`Flags` item of its class."""


BIT = Bit()


class Length(Item):
    """The length of item ``of``, carried apart from it (a class attribute that reads as an int)."""

    def __init__(self, kind: Scalar, of: str) -> None:
        self.code, self.of = kind.code, of

    def get(self, obj: object) -> int:
        return len(getattr(obj, self.of))

    def __get__(self, obj: object, owner: type | None = None):
        return self if obj is None else len(getattr(obj, self.of))


class Text(Item):
    """UTF-8 text after its u8 length (at most 255 bytes); ``label`` names it in errors."""

    def __init__(self, label: str = "") -> None:
        self.label = label

    def encode_value(self, text: str) -> bytes:
        raw = text.encode()
        try:
            return bytes((len(raw),)) + raw
        except ValueError:  # the length does not fit its byte
            raise SchemaError(f"{self.label or self.name} {text[:20]!r}... longer than 255 bytes") from None

    def encode(self, obj: object) -> bytes:
        return self.encode_value(getattr(obj, self.name))

    def decode_many(self, cursor: Cursor, count: int) -> list[str]:
        """``count`` texts from the cursor (one loop: names are most of a message's items)."""
        data, at, out = cursor.data, cursor.offset, []
        try:
            for _ in range(count):
                size = data[at]
                at += 1
                out.append(data[at:at + size].decode())
                at += size
        except IndexError:
            raise SchemaError(f"truncated {cursor.what} message: {self.label or self.name} missing") from None
        except UnicodeDecodeError as exc:
            raise SchemaError(f"{self.label or self.name} in {cursor.what} message is not UTF-8: {exc}") from None
        if at > len(data):
            raise SchemaError(f"truncated {cursor.what} message: {self.label or self.name} cut short")
        cursor.offset = at
        return out

    def read(self, cursor: Cursor, values: dict) -> None:
        data, at = cursor.data, cursor.offset
        stop = at + 1 + data[at] if at < len(data) else at + 1  # one text: no loop, no list
        if stop > len(data):
            raise SchemaError(f"truncated {cursor.what} message: {self.label or self.name} cut short")
        try:
            values[self.name] = data[at + 1:stop].decode()
        except UnicodeDecodeError as exc:
            raise SchemaError(f"{self.label or self.name} in {cursor.what} message is not UTF-8: {exc}") from None
        cursor.offset = stop


class TextList(Text):
    """A tuple of :class:`Text` after its u16 count (``label`` names one of them)."""

    _count = struct.Struct("<H")

    def encode(self, obj: object) -> bytes:
        texts = getattr(obj, self.name)
        parts = [self._count.pack(len(texts))]
        for text in texts:  # a plain loop: quicker than comprehensions for a few names
            parts.append(self.encode_value(text))
        return b"".join(parts)

    def read(self, cursor: Cursor, values: dict) -> None:
        (n,) = cursor.unpack(self._count)
        values[self.name] = tuple(self.decode_many(cursor, n))


class Rest(Item):
    """Bytes running to the end of the message (the last item)."""

    def encode(self, obj: object) -> bytes:
        return bytes(getattr(obj, self.name))

    def read(self, cursor: Cursor, values: dict) -> None:
        values[self.name] = cursor.rest()
