"""Wire format of the lockstep protocol: join, tick and done (docs/architecture.md, "The lockstep contract").

Step ``k`` of a run goes like this::

    coordinator --tick(k, t_k, messages of step k-1)--> every participant
    participant  --done(k, its messages of step k)-->   coordinator

The coordinator sends tick ``k+1`` only when every participant's done ``k`` is in, and
the tick carries the step-``k`` messages grouped by sender (sorted by name) in each
sender's publication order. Delivery and order are therefore fixed by the protocol, not by
the machine's timing.

The one-hop barrier (docs/bus.md) changes who waits for whom, not what is delivered: a
participant that also reads the other participants' dones may start step ``k+1`` as soon
as all dones of step ``k`` are in, with exactly the messages tick ``k+1`` would carry, if
the coordinator has granted it a horizon above ``k+1`` (a ``GRANT`` tick). A done records
whether its sender started the step that way or held every other done of the step before
when it started (:data:`DONE_ON_PEERS`); the coordinator grants horizons only while every
done says so, and sends ticks again otherwise.

Under a horizon, participants send the coordinator only every :data:`CHECKPOINT_STEPS`-th
done and the one before the horizon; the others go to the peers alone. A ``REPORT`` tick
asks each participant for its last two dones again (the newer one marked
:data:`DONE_ANSWER`) and for every done from then on, until the next ``GRANT``.

Ticks and dones are compact binary (``struct``): they are on the hot path. Join messages
are rare and stay JSON. Every payload starts with :data:`VERSION`.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum

from bridge.schemas.wire_types import SchemaError  # noqa: F401  (every schema's error, imported from here too)

VERSION = 1
# 2024-01-01T00:00:00Z in Unix microseconds: the Unix time of sim time 0 unless a scenario
# sets one (the vehicles' .tlog and MAVLink stamps, mavlink.epoch_us; run.mcap's log times)
DEFAULT_EPOCH_US = 1_704_067_200_000_000

_TICK_HEADER = struct.Struct("<BBQQH")  # version, kind, step, t_us, n_senders
_SENDER_HEADER = struct.Struct("<HII")  # name length, message count, block length
_DONE_HEADER = struct.Struct("<BBQIII")  # version, kind, step, n_messages, block len, summary len
_MESSAGE_HEADER = struct.Struct("<HII")  # key length, sequence number, payload length


class TickKind(IntEnum):
    """``STEP`` k, ``STOP`` at k, ``GRANT``: steps below ``step`` need no tick, or
    ``REPORT``: send the last two dones again, and every done until the next grant."""

    STEP = 0
    STOP = 1
    GRANT = 2
    REPORT = 3


DONE_FINAL = 1  # done kind bit: the answer to the stop tick, with a summary
DONE_ON_PEERS = 2  # done kind bit: the sender held every other done of the step before
DONE_ANSWER = 4  # done kind bit: the sender's newest done, sent again for a REPORT tick
_DONE_KINDS = DONE_FINAL | DONE_ON_PEERS | DONE_ANSWER
# key of a final done's summary under which the runner (not the participant) reports what it
# measured, e.g. the participant's CPU per step; summary.json lists it apart ("cpu")
RUNNER_SUMMARY_KEY = "__runner__"

# Under a granted horizon a participant with peers sends the coordinator every
# CHECKPOINT_STEPS-th done (and the one before the horizon), the peers every done.
CHECKPOINT_STEPS = 8


_TICK_KINDS = frozenset(int(kind) for kind in TickKind)


@dataclass(frozen=True)
class Message:
    """One data message on the bus.

    Attributes
    ----------
    sender : str
        Participant that published it.
    seq : int
        Per-sender sequence number, counting from 0 over the whole run.
    key : str
        Key relative to the run prefix, e.g. ``"state/quad1"``.
    payload : bytes
        Encoded body (see the other schema modules).
    """

    sender: str
    seq: int
    key: str
    payload: bytes


def encode_messages(messages: list[tuple[int, str, bytes]]) -> bytes:
    """Encode ``(seq, key, payload)`` triples of one sender into a message block."""
    parts = []
    for seq, key, payload in messages:
        key_bytes = key.encode()
        parts.append(_MESSAGE_HEADER.pack(len(key_bytes), seq, len(payload)))
        parts.append(key_bytes)
        parts.append(payload)
    return b"".join(parts)


def decode_messages(sender: str, block: memoryview | bytes, count: int,
                    wanted: Callable[[str], object] | None = None) -> list[Message]:
    """Decode a message block produced by :func:`encode_messages`.

    ``wanted``: called with each message's key; a message it answers falsy for is checked
    and skipped, not decoded (a participant's process decodes only what it routes).
    """
    view = memoryview(block)
    messages = []
    offset = 0
    try:
        for _ in range(count):
            key_len, seq, payload_len = _MESSAGE_HEADER.unpack_from(view, offset)
            offset += _MESSAGE_HEADER.size
            key = bytes(view[offset : offset + key_len]).decode()
            offset += key_len
            if offset + payload_len > len(view):
                raise SchemaError("truncated message payload")
            if wanted is None or wanted(key):
                messages.append(Message(sender, seq, key, bytes(view[offset : offset + payload_len])))
            offset += payload_len
    except (struct.error, UnicodeDecodeError) as exc:
        raise SchemaError(f"malformed message block from {sender!r}: {exc}") from exc
    if offset != len(view):
        raise SchemaError(f"{len(view) - offset} stray bytes in message block from {sender!r}")
    return messages


@dataclass(frozen=True)
class Done:
    """A participant's report that it finished a step.

    Attributes
    ----------
    step : int
        The step finished.
    n_messages : int
        Number of messages in ``block``.
    block : bytes
        The messages it published during the step (:func:`encode_messages`).
    final : bool
        True for the answer to the stop tick.
    summary : dict
        Its contribution to ``summary.json`` (final done only).
    """

    step: int
    n_messages: int = 0
    block: bytes = b""
    final: bool = False
    summary: dict = field(default_factory=dict)

    def encode(self) -> bytes:
        return encode_done(self.step, self.n_messages, self.block, self.final, self.summary)

    @classmethod
    def decode(cls, data: bytes) -> Done:
        step, n_messages, block, final, summary = decode_done(data)
        return cls(step, n_messages, block, final, summary)


def encode_done(
    step: int,
    n_messages: int,
    block: bytes,
    final: bool = False,
    summary: dict | None = None,
    on_peers: bool = False,
) -> bytes:
    """Encode a done (the hot-path form of :meth:`Done.encode`).

    ``on_peers``: the sender held every other participant's done of step ``step - 1`` when
    it started ``step`` (see the module docstring).
    """
    kind = (DONE_FINAL if final else 0) | (DONE_ON_PEERS if on_peers else 0)
    if not block and not final:  # a step that published nothing: the header is the done
        return _DONE_HEADER.pack(VERSION, kind, step, n_messages, 0, 0)
    text = json.dumps(summary or {}, sort_keys=True).encode() if final else b""
    header = _DONE_HEADER.pack(VERSION, kind, step, n_messages, len(block), len(text))
    return header + block + text if block or text else header


def done_on_peers(data: bytes) -> bool:
    """Whether an encoded done carries :data:`DONE_ON_PEERS` (no other decoding)."""
    return len(data) > 1 and bool(data[1] & DONE_ON_PEERS)


def done_is_answer(data: bytes) -> bool:
    """Whether an encoded done carries :data:`DONE_ANSWER` (no other decoding)."""
    return len(data) > 1 and bool(data[1] & DONE_ANSWER)


def as_answer(done: bytes) -> bytes:
    """``done`` (an encoded done) marked :data:`DONE_ANSWER`, otherwise the same bytes."""
    if len(done) < _DONE_HEADER.size:
        raise SchemaError("malformed done: too short to mark")
    return done[:1] + bytes((done[1] | DONE_ANSWER,)) + done[2:]


def encode_report_request() -> bytes:
    """A ``REPORT`` tick (see the module docstring)."""
    return _TICK_HEADER.pack(VERSION, TickKind.REPORT, 0, 0, 0)


def encode_grant(horizon: int) -> bytes:
    """A ``GRANT`` tick: participants may compute every step below ``horizon`` on dones."""
    return _TICK_HEADER.pack(VERSION, TickKind.GRANT, horizon, 0, 0)


def decode_done(data: bytes) -> tuple[int, int, bytes, bool, dict]:
    """Decode a done into ``(step, n_messages, block, final, summary)``."""
    if len(data) == _DONE_HEADER.size:  # nothing published, not final: the common case
        version, kind, step, n_messages, block_len, summary_len = _DONE_HEADER.unpack(data)
        if version == VERSION and not block_len and not summary_len and not kind & ~_DONE_KINDS:
            return step, n_messages, b"", bool(kind & DONE_FINAL), {}
    try:
        version, kind, step, n_messages, block_len, summary_len = _DONE_HEADER.unpack_from(data)
    except struct.error as exc:
        raise SchemaError(f"malformed done: {exc}") from exc
    if version != VERSION:
        raise SchemaError(f"done has schema version {version}, expected {VERSION}")
    if kind & ~_DONE_KINDS:
        raise SchemaError(f"done has unknown kind bits {kind:#x}")
    final = kind & DONE_FINAL
    start = _DONE_HEADER.size
    if len(data) != start + block_len + summary_len:
        raise SchemaError("done length does not match its header")
    block = data[start : start + block_len]
    summary = {}
    if summary_len:
        try:
            summary = json.loads(data[start + block_len :])
        except ValueError as exc:
            raise SchemaError(f"malformed summary in done: {exc}") from exc
    return step, n_messages, block, bool(final), summary


@dataclass(frozen=True)
class SenderBlock:
    """The step messages of one sender, as carried by a tick."""

    sender: str
    n_messages: int
    block: bytes


@dataclass(frozen=True)
class Tick:
    """The coordinator's order to compute a step.

    Attributes
    ----------
    step : int
        Step to compute, from 0.
    t_us : int
        Simulated time at the start of the step, microseconds.
    kind : TickKind
        ``STEP``, or ``STOP`` to finish and report a summary.
    blocks : tuple of SenderBlock
        Messages of the previous step, sorted by sender name.
    """

    step: int
    t_us: int
    kind: TickKind = TickKind.STEP
    blocks: tuple[SenderBlock, ...] = ()

    def encode(self) -> bytes:
        return encode_tick(
            self.step, self.t_us, self.kind, [(b.sender, b.n_messages, b.block) for b in self.blocks]
        )

    @classmethod
    def decode(cls, data: bytes) -> Tick:
        step, t_us, kind, raw_blocks = decode_tick(data)
        blocks = tuple(SenderBlock(name, n, block) for name, n, block in raw_blocks)
        return cls(step, t_us, TickKind(kind), blocks)

    def messages(self) -> list[Message]:
        """All carried messages, in delivery order."""
        return block_messages([(b.sender, b.n_messages, b.block) for b in self.blocks])


@dataclass(frozen=True)
class JoinRequest:
    """A participant asking to take part in a run (sent as a zenoh query payload)."""

    name: str
    publishes: tuple[str, ...]
    subscribes: tuple[str, ...]
    pid: int
    host: str

    def encode(self) -> bytes:
        return json.dumps(
            {
                "version": VERSION,
                "name": self.name,
                "publishes": list(self.publishes),
                "subscribes": list(self.subscribes),
                "pid": self.pid,
                "host": self.host,
            },
            sort_keys=True,
        ).encode()

    @classmethod
    def decode(cls, data: bytes) -> JoinRequest:
        try:
            raw = json.loads(data)
            if raw.get("version") != VERSION:
                raise SchemaError(f"join request has schema version {raw.get('version')}")
            return cls(
                str(raw["name"]),
                tuple(raw["publishes"]),
                tuple(raw["subscribes"]),
                int(raw["pid"]),
                str(raw["host"]),
            )
        except (ValueError, KeyError, TypeError) as exc:
            if isinstance(exc, SchemaError):
                raise
            raise SchemaError(f"malformed join request: {exc}") from exc


@dataclass(frozen=True)
class JoinReply:
    """The coordinator's answer to a :class:`JoinRequest`."""

    accepted: bool
    reason: str = ""

    def encode(self) -> bytes:
        return json.dumps({"version": VERSION, "accepted": self.accepted, "reason": self.reason}).encode()

    @classmethod
    def decode(cls, data: bytes) -> JoinReply:
        try:
            raw = json.loads(data)
            return cls(bool(raw["accepted"]), str(raw.get("reason", "")))
        except (ValueError, KeyError, TypeError) as exc:
            raise SchemaError(f"malformed join reply: {exc}") from exc


def encode_tick(step: int, t_us: int, kind: int, blocks: list[tuple[str, int, bytes]]) -> bytes:
    """Encode a tick from ``(sender, n_messages, block)`` triples (hot-path form)."""
    if not blocks:  # nobody published during the previous step: the header is the tick
        return _TICK_HEADER.pack(VERSION, kind, step, t_us, 0)
    parts = [_TICK_HEADER.pack(VERSION, int(kind), step, t_us, len(blocks))]
    for sender, n_messages, block in blocks:
        name = sender.encode()
        parts.append(_SENDER_HEADER.pack(len(name), n_messages, len(block)))
        parts.append(name)
        parts.append(block)
    return b"".join(parts)


def decode_tick(data: bytes) -> tuple[int, int, int, list[tuple[str, int, bytes]]]:
    """Decode a tick into ``(step, t_us, kind, [(sender, n_messages, block), ...])``."""
    if len(data) == _TICK_HEADER.size:  # no messages: the common case, without a memoryview
        version, kind, step, t_us, n_senders = _TICK_HEADER.unpack(data)
        if version == VERSION and not n_senders and kind in _TICK_KINDS:
            return step, t_us, kind, []
    view = memoryview(data)
    try:
        version, kind, step, t_us, n_senders = _TICK_HEADER.unpack_from(view)
        if version != VERSION:
            raise SchemaError(f"tick has schema version {version}, expected {VERSION}")
        if kind not in _TICK_KINDS:
            raise SchemaError(f"tick has unknown kind {kind}")
        offset = _TICK_HEADER.size
        blocks = []
        for _ in range(n_senders):
            name_len, n_messages, block_len = _SENDER_HEADER.unpack_from(view, offset)
            offset += _SENDER_HEADER.size
            name = bytes(view[offset : offset + name_len]).decode()
            offset += name_len
            blocks.append((name, n_messages, bytes(view[offset : offset + block_len])))
            offset += block_len
    except (struct.error, UnicodeDecodeError) as exc:
        raise SchemaError(f"malformed tick: {exc}") from exc
    if offset != len(view):
        raise SchemaError("tick length does not match its contents")
    return step, t_us, kind, blocks


def block_messages(blocks: list[tuple[str, int, bytes]],
                   wanted: Callable[[str], object] | None = None) -> list[Message]:
    """All messages of decoded tick blocks, in delivery order (``wanted``: only the
    messages whose key it answers truthy for, :func:`decode_messages`)."""
    out: list[Message] = []
    for sender, n_messages, block in blocks:
        out.extend(decode_messages(sender, block, n_messages, wanted))
    return out
