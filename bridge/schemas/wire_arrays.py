"""Wire types for numpy arrays and nested records (the scalar and text types: wire_types).

An :class:`Array` whose shape is all integers is fixed-size and packed with its
neighbours; one whose shape names other items (a list's count, a :class:`Length`) is
variable-size, and the layout (bridge.schemas.layout) resolves its shape before reading it.
"""

from __future__ import annotations

import dataclasses
import math
import struct

import numpy as np

from bridge.schemas.wire_types import Cursor, Item, SchemaError


class Array(Item):
    """A numpy array of ``dtype``; ``shape`` holds ints or names of items whose length it takes.

    Parameters
    ----------
    dtype : str
        Wire dtype, e.g. ``"<f4"``; the decoded array has it (``as_type`` converts it).
    shape : tuple of int or str
        A name stands for that item's value (an int) or its length (a tuple, an array).
    as_type : type, optional
        Decode to this type: ``bool`` (an array), ``tuple`` (a tuple of Python scalars).
    present : str, optional
        Name of a flag: without it the array decodes as None; None encodes as zeros.
    """

    def __init__(self, dtype: str, shape: tuple, as_type: type | None = None, present: str | None = None) -> None:
        self.dtype, self.shape, self.as_type, self.present = np.dtype(dtype), tuple(shape), as_type, present
        if all(isinstance(n, int) for n in self.shape):  # fixed size: packed with its neighbours
            self.width = math.prod(self.shape)
            self.code = f"{self.width}{self.dtype.char}"

    def get(self, obj: object) -> list:
        value = getattr(obj, self.name)
        if value is None and self.present:
            return [0] * self.width
        return self._flat(value, self.shape).tolist()

    def put(self, values: dict, raw: tuple) -> None:
        if self.present and not values[self.present]:
            values[self.name] = None
        else:
            array = np.array(raw, self.dtype)
            values[self.name] = self._convert(array if len(self.shape) == 1 else array.reshape(self.shape))

    def read_shaped(self, cursor: Cursor, values: dict, shape: tuple) -> None:
        """Read the array of ``shape`` (its names resolved by the layout) into ``values``."""
        count = math.prod(shape)
        stop = cursor.offset + count * self.dtype.itemsize
        if stop > len(cursor.view):
            raise SchemaError(f"truncated {cursor.what} message: {self.name} cut short")
        if self.as_type is tuple:
            values[self.name] = struct.unpack_from(f"<{count}{self.dtype.char}", cursor.view, cursor.offset)
        else:
            array = np.frombuffer(cursor.view, self.dtype, count, cursor.offset).copy()
            values[self.name] = self._convert(array.reshape(shape) if len(shape) > 1 else array)
        cursor.offset = stop

    def _flat(self, value, shape: list) -> np.ndarray:
        try:
            return np.asarray(value, self.dtype).reshape(shape)
        except ValueError:
            raise SchemaError(f"{self.name} has shape {np.shape(value)}, expected {tuple(shape)}") from None

    def _convert(self, array: np.ndarray):
        if self.as_type is None:
            return array
        return tuple(array.tolist()) if self.as_type is tuple else array.astype(self.as_type)


class Nested(Item):
    """A dataclass of fixed-size :func:`~bridge.schemas.codec.wire` fields, packed in place."""

    def __init__(self, cls: type) -> None:
        self.cls = cls
        self.items = [f.metadata["wire"].bind(f.name) for f in dataclasses.fields(cls)]
        if any(item.code is None for item in self.items):
            raise TypeError(f"{cls.__name__} has a variable-size field; it cannot be nested")
        self.code = "".join(item.code for item in self.items)
        self.width = sum(item.width for item in self.items)
        self.layout = struct.Struct("<" + self.code)

    def pack(self, value: object) -> bytes:
        """The bytes of one record ``value``."""
        try:
            return self.layout.pack(*self.values(value))
        except (struct.error, OverflowError) as exc:
            raise SchemaError(f"cannot encode {value}: {exc}") from None

    def values(self, value: object) -> list:
        out = []
        for item in self.items:
            out.extend((item.get(value),) if item.width == 1 else item.get(value))
        return out

    def get(self, obj: object) -> list:
        return self.values(getattr(obj, self.name))

    def build(self, raw: tuple) -> object:
        values: dict = {}
        at = 0
        for item in self.items:
            item.put(values, raw[at] if item.width == 1 else raw[at:at + item.width])
            at += item.width
        return self.cls(**values)

    def put(self, values: dict, raw: tuple) -> None:
        values[self.name] = self.build(raw)


class Records(Nested):
    """A tuple of :class:`Nested` records after its u16 count."""

    _count = struct.Struct("<H")

    def __init__(self, cls: type) -> None:
        super().__init__(cls)
        self.code, self.width = None, 1

    def encode(self, obj: object) -> bytes:
        records = getattr(obj, self.name)
        return self._count.pack(len(records)) + b"".join(self.pack(r) for r in records)

    def read(self, cursor: Cursor, values: dict) -> None:
        (n,) = cursor.unpack(self._count)
        values[self.name] = tuple(self.build(cursor.unpack(self.layout)) for _ in range(n))
