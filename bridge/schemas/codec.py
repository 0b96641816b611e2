"""Declare a bus payload once: its fields' wire types give the layout, encode, decode and checks.

A payload is a frozen dataclass whose fields carry their wire type (:func:`wire`), and the
:func:`payload` decorator derives the rest::

    @payload(version=1, tag=Tag.GIMBAL, what="GIMBAL")
    @dataclass(frozen=True)
    class GimbalReport:
        t_us: int = wire(U64)  # simulated time, µs
        pan_rad: float = wire(F64)
        tilt_rad: float = wire(F64)
        frame: GimbalFrame = wire(Enum(GimbalFrame, "gimbal frame"), default=GimbalFrame.WORLD)

Every message starts with the ``version`` byte (and the ``tag`` byte, when the payload has
one), then the items in declaration order, or in ``order`` when the bytes on the wire run in
another order than the constructor's arguments. Items that are not fields (a length carried
apart from what it measures, a flags byte packing several bools) are class attributes of
:class:`Length` and :class:`Flags`; they read as properties too. Consecutive fixed-size items
are packed by one little-endian ``struct``; strings, lists, arrays and trailing bytes follow
their own rule (:mod:`bridge.schemas.wire_types`). Any short, long, wrongly versioned or
wrongly tagged buffer raises :class:`SchemaError` naming the payload (``what``).
"""

from __future__ import annotations

import dataclasses
import operator
import struct
from collections.abc import Callable

import numpy as np

from bridge.schemas.wire_types import (  # noqa: F401  (payload modules take the wire types from here)
    BIT, BOOL, F32, F64, I8, U8, U16, U32, U64, Array, Bit, Cursor, Enum, Flags, IPv4, Item, Length, Nested, Records,
    Rest, Scalar, SchemaError, Text, TextList,
)


def wire(kind: Item, **field_options) -> dataclasses.Field:
    """A dataclass field carried on the wire as ``kind`` (other options go to ``field``)."""
    return dataclasses.field(metadata={"wire": kind}, **field_options)


class _Block:
    """Consecutive fixed-size arrays of one dtype inside a run: one numpy call for all of them."""

    def __init__(self, items: list[Array], at: int) -> None:
        self.items, self.start = items, at
        self.stop = at + sum(item.width for item in items)
        self.width, self.dtype = self.stop - self.start, items[0].dtype

    def values(self, obj: object) -> list:
        parts = [np.zeros(item.width) if item.present and getattr(obj, item.name) is None
                 else getattr(obj, item.name) for item in self.items]
        try:
            flat = np.concatenate(parts, dtype=self.dtype, axis=None)
        except ValueError as exc:
            raise SchemaError(f"cannot encode {', '.join(i.name for i in self.items)}: {exc}") from None
        if flat.size != self.width:
            shapes = ", ".join(f"{i.name} {np.shape(v)}" for i, v in zip(self.items, parts))
            raise SchemaError(f"array shapes {shapes} do not match {[i.shape for i in self.items]}")
        return flat.tolist()

    def put(self, values: dict, raw: tuple) -> None:
        flat, at = np.array(raw[self.start:self.stop], self.dtype), 0
        for item in self.items:
            if item.present and not values[item.present]:
                values[item.name] = None
            else:
                part = flat[at:at + item.width]
                values[item.name] = item._convert(part if len(item.shape) == 1 else part.reshape(item.shape))
            at += item.width


class _Run:
    """Consecutive fixed-size items, packed by one ``struct`` (after the header, if first)."""

    def __init__(self, items: list[Item], header: bytes, what: str) -> None:
        self.items, self.header, self.what = items, tuple(header), what
        self.layout = struct.Struct("<" + "B" * len(header) + "".join(item.code for item in items))
        plain = all(isinstance(item, Scalar) and item.to_wire is item.from_wire is None for item in items)
        # plain scalars (the common case) go through one attrgetter and one dict update
        self.names = tuple(item.name for item in items) if plain else None
        self.getter = operator.attrgetter(*self.names) if plain and items else None
        self.steps, at = [], len(header)  # (item or _Block, first value, value count)
        for item in items:
            last = self.steps[-1][0] if self.steps else None
            if isinstance(item, Array) and isinstance(last, (Array, _Block)) and last.dtype == item.dtype:
                block = last if isinstance(last, _Block) else _Block([last], self.steps[-1][1])
                block.items.append(item)
                block.stop += item.width
                block.width += item.width
                self.steps[-1] = (block, block.start, block.width)
            else:
                self.steps.append((item, at, item.width))
            at += item.width
        # blocks and multi-value items extend the values, single values are appended
        self.encoders = [(step.values if isinstance(step, _Block) else step.get, width != 1 or isinstance(
            step, _Block)) for step, _, width in self.steps]

    def encode(self, obj: object) -> bytes:
        if self.getter is not None:
            got = self.getter(obj)
            values = (*self.header, *got) if len(self.names) > 1 else (*self.header, got)
        else:
            values = list(self.header)
            for get, many in self.encoders:
                if many:
                    values.extend(get(obj))
                else:
                    values.append(get(obj))
        try:
            return self.layout.pack(*values)
        except (struct.error, OverflowError) as exc:
            raise SchemaError(f"cannot encode {self.what} message: {exc}") from None

    def read(self, cursor: Cursor, values: dict) -> None:
        raw = cursor.unpack(self.layout)
        if self.names is not None:
            values.update(zip(self.names, raw[len(self.header):]))
            return
        for step, at, width in self.steps:
            if isinstance(step, _Block):
                step.put(values, raw)
            else:
                step.put(values, raw[at] if width == 1 else raw[at:at + width])


class Layout:
    """How one payload class sits on the wire, derived from its declaration.

    Attributes
    ----------
    what : str
        The payload's name in error messages.
    version, tag : int
        The first byte and, if ``tag`` is not None, the second.
    head : struct.Struct
        The header and the fixed items that follow it directly.
    size : int or None
        Bytes of every message when all items are fixed-size, else None.
    """

    def __init__(self, cls: type, items: list[Item], version: int, tag: int | None, what: str,
                 validate: Callable | None) -> None:
        self.cls, self.what, self.version, self.tag = cls, what, version, tag
        self.header = bytes((version,)) if tag is None else bytes((version, int(tag)))
        self.fields = tuple(f.name for f in dataclasses.fields(cls))
        self.validate = validate
        self.parts: list[_Run | Item] = []
        run: list[Item] = []
        for item in items:
            if item.code is not None:
                run.append(item)
                continue
            if run or not self.parts:
                self.parts.append(_Run(run, b"" if self.parts else self.header, what))
            run = []
            self.parts.append(item)
        if run or not self.parts:
            self.parts.append(_Run(run, b"" if self.parts else self.header, what))
        self.head = self.parts[0].layout
        self.size = self.head.size if len(self.parts) == 1 else None
        self.encoders = tuple(part.encode for part in self.parts)
        self.readers = tuple(part.read for part in self.parts)

    def encode(self, obj: object) -> bytes:
        if self.validate is not None:
            self.validate(obj)
        return b"".join([encode(obj) for encode in self.encoders])

    def decode(self, data: bytes) -> object:
        self._check_header(data)
        if self.size is not None and len(data) != self.size:
            raise SchemaError(f"{self.what} message of {len(data)} bytes, expected {self.size}")
        cursor = Cursor(data, self.what)
        values: dict = {}
        for read in self.readers:
            read(cursor, values)
        cursor.end()
        try:
            obj = self.cls(**{name: values[name] for name in self.fields})
            if self.validate is not None:
                self.validate(obj)
        except SchemaError:
            raise
        except ValueError as exc:
            raise SchemaError(f"{self.what} message: {exc}") from None
        return obj

    def _check_header(self, data: bytes) -> None:
        if len(data) < len(self.header):
            raise SchemaError(f"truncated {self.what} message: {len(data)} bytes")
        if data[0] != self.version:
            raise SchemaError(f"{self.what} message has schema version {data[0]}, expected {self.version}")
        if self.tag is not None and data[1] != self.tag:
            raise SchemaError(f"expected a {self.what} message, got tag {data[1]}")


def payload(version: int, tag: int | None = None, what: str | None = None, order: tuple[str, ...] = (),
            validate: Callable | None = None) -> Callable[[type], type]:
    """Give a dataclass of :func:`wire` fields ``encode``, ``decode`` and its ``wire_layout``.

    Parameters
    ----------
    version : int
        Schema version, the first byte of every message.
    tag : int, optional
        Topic tag, the second byte (payloads of one module share a version and differ by tag).
    what : str, optional
        The payload's name in error messages (default: the class name).
    order : tuple of str, optional
        Wire order of the items by name, when it is not their declaration order; it must
        name every item once.
    validate : callable, optional
        ``validate(obj)`` raises ValueError for a value that may not go on the wire; it runs
        before encoding and after decoding (there as :class:`SchemaError`).
    """
    def decorate(cls: type) -> type:
        items = _items(cls, order)
        layout = Layout(cls, items, version, tag, what or cls.__name__, validate)
        encode_with, decode_with = layout.encode, layout.decode

        def encode(self) -> bytes:
            return encode_with(self)

        def decode(_cls, data: bytes):
            return decode_with(data)

        encode.__doc__ = f"The wire bytes of this {layout.what} message (SchemaError if it cannot be one)."
        decode.__doc__ = f"A {layout.what} message from its bytes; SchemaError if they are not one."
        cls.wire_layout, cls.encode, cls.decode = layout, encode, classmethod(decode)
        return cls
    return decorate


def _items(cls: type, order: tuple[str, ...]) -> list[Item]:
    named, bits = {}, set()
    for f in dataclasses.fields(cls):
        if "wire" not in f.metadata:
            raise TypeError(f"{cls.__name__}.{f.name} has no wire type (declare it with wire(...))")
        if isinstance(f.metadata["wire"], Bit):
            bits.add(f.name)
        else:
            named[f.name] = f.metadata["wire"]
    for name, value in vars(cls).items():
        if isinstance(value, (Length, Flags)):
            named[name] = value
            bits -= {bit for bit, _ in getattr(value, "bits", ())}
    if bits:
        raise TypeError(f"{cls.__name__} fields {sorted(bits)} are bits of no Flags item")
    named = {name: item.bind(name) for name, item in named.items()}
    if any(isinstance(item, (Length, Flags)) for item in named.values()) and not order:
        raise TypeError(f"{cls.__name__} has items that are not fields: give their wire order")
    if order:
        if sorted(order) != sorted(named):
            raise TypeError(f"{cls.__name__} order {order} does not name each of {tuple(named)} once")
        return [named[name] for name in order]
    return list(named.values())


def encode_text(text: str, what: str = "name") -> bytes:
    """``text`` as UTF-8 after its u8 length, as a :class:`Text` item encodes it."""
    return Text().bind(what).encode_value(text)
