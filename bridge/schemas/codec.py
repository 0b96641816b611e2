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
their own rule (:mod:`bridge.schemas.wire_types`, :mod:`bridge.schemas.wire_arrays`); the
encode and decode functions are compiled from the layout (:mod:`bridge.schemas.layout`). Any
short, long, wrongly versioned or wrongly tagged buffer raises :class:`SchemaError` naming the
payload (``what``).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

from bridge.schemas.layout import Layout
from bridge.schemas.wire_arrays import Array, Nested, Records  # noqa: F401  (payload modules import them here)
from bridge.schemas.wire_types import (  # noqa: F401
    BIT, BOOL, F32, F64, I8, U8, U16, U32, U64, Bit, Enum, Flags, IPv4, Item, Length, Rest, Scalar, SchemaError,
    Text, TextList,
)


def wire(kind: Item, **field_options) -> dataclasses.Field:
    """A dataclass field carried on the wire as ``kind`` (other options go to ``field``)."""
    return dataclasses.field(metadata={"wire": kind}, **field_options)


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
        encode, decode = layout.encode, layout.decode
        encode.__qualname__, decode.__qualname__ = f"{cls.__qualname__}.encode", f"{cls.__qualname__}.decode"
        encode.__doc__ = f"The wire bytes of this {layout.what} message (SchemaError if it cannot be one)."
        decode.__doc__ = f"A {layout.what} message from its bytes; SchemaError if they are not one."
        cls.wire_layout, cls.encode, cls.decode = layout, encode, staticmethod(decode)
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


@functools.cache
def _text_item(what: str) -> Text:
    """The :class:`Text` item bound to field ``what`` (one per field name, made once)."""
    return Text().bind(what)


def encode_text(text: str, what: str = "name") -> bytes:
    """``text`` as UTF-8 after its u8 length, as a :class:`Text` item encodes it."""
    return _text_item(what).encode_value(text)
