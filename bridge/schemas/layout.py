"""The layout of one payload class, and its encode/decode compiled from the declaration.

:class:`Layout` splits a payload's items (bridge.schemas.codec) into runs of fixed-size
items, each packed by one ``struct``, and variable-size items between them. From that it
writes the source of one ``encode`` and one ``decode`` function and compiles it, as
``dataclasses`` writes ``__init__``: the functions do what an interpreter loop over the
items would do, without a call per field, so a declared payload costs what a hand-written
one did (these sit on the bus hot path). ``Layout.source`` shows the generated code.
"""

from __future__ import annotations

import dataclasses
import struct
from collections.abc import Callable

import numpy as np

from bridge.schemas.wire_arrays import Array
from bridge.schemas.wire_types import Cursor, Flags, Item, Length, Scalar, SchemaError


class _Block:
    """Consecutive fixed-size arrays of one dtype inside a run: one numpy call for all of them."""

    def __init__(self, first: Array, at: int) -> None:
        self.items, self.start, self.stop, self.dtype = [first], at, at + first.width, first.dtype

    def add(self, item: Array) -> None:
        self.items.append(item)
        self.stop += item.width

    def values(self, obj: object) -> list:
        parts = [np.zeros(item.width) if item.present and getattr(obj, item.name) is None
                 else getattr(obj, item.name) for item in self.items]
        try:
            flat = np.concatenate(parts, dtype=self.dtype, axis=None)
        except ValueError as exc:
            raise SchemaError(f"cannot encode {', '.join(i.name for i in self.items)}: {exc}") from None
        if flat.size != self.stop - self.start:
            shapes = ", ".join(f"{i.name} {np.shape(v)}" for i, v in zip(self.items, parts))
            raise SchemaError(f"array shapes {shapes} do not match {[i.shape for i in self.items]}")
        return flat.tolist()


def _steps(items: list[Item], at: int) -> list[tuple[Item | _Block, int, int]]:
    """``(item or block, first value, value count)`` of a run, same-dtype arrays grouped."""
    steps = []
    for item in items:
        last = steps[-1][0] if steps else None
        if isinstance(item, Array) and isinstance(last, (Array, _Block)) and last.dtype == item.dtype:
            block = last if isinstance(last, _Block) else _Block(last, steps[-1][1])
            block.add(item)
            steps[-1] = (block, block.start, block.stop - block.start)
        else:
            steps.append((item, at, item.width))
        at += item.width
    return steps


class Layout:
    """How one payload class sits on the wire, derived from its declaration.

    Attributes
    ----------
    what : str
        The payload's name in error messages.
    head : struct.Struct
        The header (version, tag) and the fixed items that follow it directly.
    size : int or None
        Bytes of every message when all items are fixed-size, else None.
    source : str
        The generated ``encode(obj)`` and ``decode(data)``.
    """

    def __init__(self, cls: type, items: list[Item], version: int, tag: int | None, what: str,
                 validate: Callable | None) -> None:
        self.what = what
        header = (version,) if tag is None else (version, int(tag))
        runs: list[list[Item] | Item] = [[]]  # fixed runs (lists) and variable items
        for item in items:
            if item.code is not None and isinstance(runs[-1], list):
                runs[-1].append(item)
            elif item.code is not None:
                runs.append([item])
            else:
                runs.append(item)
        self.env = {"_cls": cls, "_validate": validate, "_SchemaError": SchemaError, "_Cursor": Cursor,
                    "_asarray": np.asarray, "_pack": struct.pack,
                    "_what": what, "_pack_errors": (struct.error, OverflowError)}
        pack_args, reads = [], []
        lengths = {item.name for item in items if isinstance(item, Length)}  # these are ints already
        for k, run in enumerate(runs):
            if isinstance(run, list):
                layout = struct.Struct("<" + "B" * len(header) * (k == 0) + "".join(i.code for i in run))
                self.env[f"_s{k}"] = layout
                args, lines = self._run(k, run, header if k == 0 else ())
                pack_args.append(f"_s{k}.pack({', '.join(args)})")
                reads.append(f"r = _s{k}.unpack(data)" if len(runs) == 1 else f"r = c.unpack(_s{k})")
                reads += lines
            elif isinstance(run, Array):  # inline: numpy (or struct, for a tuple) does the work
                self.env[f"_r{k}"], self.env[f"_dt{k}"] = run.read_shaped, run.dtype
                dims = self._dims(run, "obj.{}", lengths)
                if run.as_type is tuple:
                    pack_args.append(f"_pack('<%d{run.dtype.char}' % ({dims[:-1]}), *obj.{run.name})")
                else:
                    pack_args.append(f"_asarray(obj.{run.name}, _dt{k}).reshape(({dims})).tobytes()")
                reads.append(f"_r{k}(c, v, ({self._dims(run, 'v[{!r}]', lengths)}))")
            else:
                self.env[f"_e{k}"], self.env[f"_r{k}"] = run.encode, run.read
                pack_args.append(f"_e{k}(obj)")
                reads.append(f"_r{k}(c, v)")
        self.head = self.env["_s0"]
        self.size = self.head.size if len(runs) == 1 else None
        self.source = self._source(header, pack_args, reads, cls, validate)
        exec(compile(self.source, f"<payload {what}>", "exec"), self.env)  # noqa: S102 (our own source)
        self.encode, self.decode = self.env["encode"], self.env["decode"]

    @staticmethod
    def _dims(array: Array, value: str, lengths: set[str]) -> str:
        """Source of the shape tuple of a variable ``array``, its items read as ``value``."""
        dims = [str(n) if isinstance(n, int) else value.format(n) if n in lengths else f"len({value.format(n)})"
                for n in array.shape]
        return ", ".join(dims) + ("," if len(dims) == 1 else "")

    def _run(self, k: int, run: list[Item], header: tuple) -> tuple[list[str], list[str]]:
        """The ``pack`` arguments and the decoding lines of fixed run ``k``."""
        args, lines = [str(b) for b in header], []
        for j, (step, at, width) in enumerate(_steps(run, len(header))):
            name = f"_{k}_{j}"
            if isinstance(step, Scalar) and step.to_wire is None:
                args.append(f"obj.{step.name}")
            elif isinstance(step, Scalar):
                self.env["_t" + name] = step.to_wire
                args.append(f"_t{name}(obj.{step.name})")
            elif isinstance(step, Length):
                args.append(f"len(obj.{step.of})")
            elif isinstance(step, Flags):
                args.append(" | ".join(f"({bit} if obj.{n} else 0)" for n, bit in step.bits))
            else:  # arrays, array blocks and nested records give their values as a list
                self.env["_g" + name] = step.values if isinstance(step, _Block) else step.get
                args.append(f"*_g{name}(obj)")
            if isinstance(step, Flags):
                lines += [f"f = r[{at}]"] + [f"v[{n!r}] = bool(f & {bit})" for n, bit in step.bits]
            elif isinstance(step, Scalar) and step.from_wire is not None:
                self.env["_f" + name] = step.from_wire
                lines.append(f"v[{step.name!r}] = _f{name}(r[{at}])")
            elif isinstance(step, (Scalar, Length)):
                lines.append(f"v[{step.name!r}] = r[{at}]")
            elif isinstance(step, _Block):
                lines += self._block_lines(name, step)
            else:
                self.env["_p" + name] = step.put
                lines.append(f"_p{name}(v, r[{at}:{at + width}])")
        return args, lines

    def _block_lines(self, name: str, block: _Block) -> list[str]:
        """Decoding lines of an array block: one array, a view of it per item."""
        self.env["_array"], self.env["_dt" + name] = np.array, block.dtype
        lines, at = [f"b = _array(r[{block.start}:{block.stop}], _dt{name})"], 0
        for i, item in enumerate(block.items):
            part = f"b[{at}:{at + item.width}]" + (f".reshape({item.shape})" if len(item.shape) > 1 else "")
            if item.as_type is not None:
                self.env[f"_cv{name}_{i}"] = item._convert
                part = f"_cv{name}_{i}({part})"
            lines.append(f"v[{item.name!r}] = {part}" + (f" if v[{item.present!r}] else None" if item.present else ""))
            at += item.width
        return lines

    def _source(self, header: tuple, pack_args: list[str], reads: list[str], cls: type,
                validate: Callable | None) -> str:
        fields = ", ".join(f"v[{f.name!r}]" for f in dataclasses.fields(cls))
        check = [f"if len(data) < {len(header)}:",
                 "    raise _SchemaError(f'truncated {_what} message: {len(data)} bytes')",
                 f"if data[0] != {header[0]}:",
                 f"    raise _SchemaError(f'{{_what}} message has schema version {{data[0]}}, expected {header[0]}')"]
        if len(header) > 1:
            check += [f"if data[1] != {header[1]}:",
                      "    raise _SchemaError(f'expected a {_what} message, got tag {data[1]}')"]
        if self.size is not None:
            check += [f"if len(data) != {self.size}:",
                      f"    raise _SchemaError(f'{{_what}} message of {{len(data)}} bytes, expected {self.size}')"]
        else:
            check.append("c = _Cursor(data, _what)")
        body = ["v = {}"] + reads + ([] if self.size is not None else ["c.end()"])
        built = ["try:", f"    obj = _cls({fields})"] + (["    _validate(obj)"] if validate else []) + [
            "except _SchemaError:", "    raise", "except ValueError as exc:",
            "    raise _SchemaError(f'{_what} message: {exc}') from None", "return obj"]
        joined = pack_args[0] if len(pack_args) == 1 else "b''.join((" + ", ".join(pack_args) + "))"
        encode = (["def encode(obj):"] + (["    _validate(obj)"] if validate else []) +
                  ["    try:", f"        return {joined}",
                   "    except _SchemaError:", "        raise",
                   "    except (*_pack_errors, ValueError) as exc:  # a value out of range, an array of the wrong size",
                   "        raise _SchemaError(f'cannot encode {_what} message: {exc}') from None"])
        decode = ["def decode(data):"] + ["    " + line for line in check + body + built]
        return "\n".join(encode + [""] + decode) + "\n"
