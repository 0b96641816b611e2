"""Inbox routing: a participant maps key patterns to decoders once; ``step`` gets values.

A participant declares ``subscribes`` as a mapping from key patterns (relative, with
``{name}`` expanded) to schema decoders (``BodyState.decode``, ``None`` for raw bytes).
Each step the SDK hands ``step`` an :class:`Inbox`: the step's messages in delivery order
(sender by name, each sender's in publication order), each decoded once by the decoder of
the first pattern it matches. A participant asks for what it needs by pattern::

    subscribes = {"state/quad1": BodyState.decode, "mav/1/out": None}
    ...
    state = inbox.latest("state/quad1", default=self.state)
    frames = inbox.payload("mav/1/out")

A plain sequence of patterns is the same as a mapping to ``None`` (raw payloads).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any, NamedTuple

import zenoh

from bridge.schemas.clock import Message

Decoder = Callable[[bytes], Any] | None
_ABSENT = object()


class Received(NamedTuple):
    """One delivered message, decoded.

    Attributes
    ----------
    sender : str
        Participant that published it.
    seq : int
        Its per-sender sequence number.
    key : str
        Key relative to the run prefix.
    payload : bytes
        The raw body.
    value : Any
        ``payload`` decoded by the pattern's decoder (``payload`` itself without one).
    pattern : str
        The subscription pattern it was routed by.
    """

    sender: str
    seq: int
    key: str
    payload: bytes
    value: Any
    pattern: str


class Inbox(Sequence[Received]):
    """The messages of the previous step that match the subscriptions, decoded and routed."""

    __slots__ = ("_items", "_by_pattern")

    def __init__(self, items: list[Received]) -> None:
        self._items = items
        self._by_pattern: dict[str, list[Received]] = {}
        for item in items:
            self._by_pattern.setdefault(item.pattern, []).append(item)

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, index):
        return self._items[index]

    def __iter__(self) -> Iterator[Received]:
        return iter(self._items)

    def __repr__(self) -> str:
        return f"Inbox({len(self._items)} messages)"

    def get(self, pattern: str) -> list[Received]:
        """Every message routed by subscription ``pattern``, in delivery order."""
        return self._by_pattern.get(pattern, [])

    def values(self, pattern: str) -> list[Any]:
        """The decoded values routed by ``pattern``, in delivery order."""
        return [item.value for item in self._by_pattern.get(pattern, ())]

    def latest(self, pattern: str, default: Any = None) -> Any:
        """The last decoded value routed by ``pattern``, or ``default`` if none came."""
        items = self._by_pattern.get(pattern)
        return items[-1].value if items else default

    def payload(self, pattern: str) -> bytes:
        """The raw payloads routed by ``pattern``, concatenated (e.g. MAVLink frames)."""
        items = self._by_pattern.get(pattern)
        if not items:
            return b""
        if len(items) == 1:
            return items[0].payload
        return b"".join(item.payload for item in items)


EMPTY_INBOX = Inbox([])
Routed = tuple[Message, str, Decoder]  # a message, the pattern it is routed by and its decoder


class Router:
    """Routes messages to a participant's subscription patterns (decisions cached per key).

    Parameters
    ----------
    subscriptions : mapping of pattern -> decoder
        Expanded relative key patterns and their decoders (None: raw bytes).
    """

    def __init__(self, subscriptions: Mapping[str, Decoder]) -> None:
        self.subscriptions = dict(subscriptions)
        self._exprs = tuple((pattern, zenoh.KeyExpr(pattern), decoder)
                            for pattern, decoder in self.subscriptions.items())
        self._routes: dict[str, tuple[str, Decoder] | None] = {}

    @property
    def patterns(self) -> tuple[str, ...]:
        return tuple(self.subscriptions)

    def route(self, key: str) -> tuple[str, Decoder] | None:
        """The first ``(pattern, decoder)`` matching ``key``, or None."""
        try:
            return self._routes[key]
        except KeyError:
            expr = zenoh.KeyExpr(key)
            hit = next(((pattern, decoder) for pattern, sub, decoder in self._exprs
                        if sub.intersects(expr)), None)
            self._routes[key] = hit
            return hit

    def routed(self, messages: Sequence[Message]) -> list[Routed]:
        """The ``messages`` this router routes, each with its pattern and decoder."""
        routed = []
        for message in messages:
            hit = self.route(message.key)
            if hit is not None:
                routed.append((message, *hit))
        return routed

    def inbox(self, messages: Sequence[Message]) -> Inbox:
        """The :class:`Inbox` of ``messages`` (already in delivery order)."""
        return decoded_inbox(self.routed(messages)) if messages else EMPTY_INBOX


def decoded_inbox(routed: Sequence[Routed]) -> Inbox:
    """The :class:`Inbox` of messages already routed (in delivery order), each decoded here."""
    if not routed:
        return EMPTY_INBOX
    return Inbox([Received(message.sender, message.seq, message.key, message.payload,
                           message.payload if decoder is None else decoder(message.payload), pattern)
                  for message, pattern, decoder in routed])


class Fanout:
    """Routes each step's messages to several participants' :class:`Router` at once.

    Which routers take a key, and by which pattern, is found once per key for the whole
    run; a step then costs one look-up per message and one entry per delivery, instead of
    every participant routing every message (the in-process bus, 13 participants and
    about 32 messages a step in ``relays-cooperative``, each message reaching 2-3).

    Parameters
    ----------
    routers : sequence of Router
        One per participant, in the order :meth:`split` returns their messages.
    """

    def __init__(self, routers: Sequence[Router]) -> None:
        self.routers = tuple(routers)
        self._takers: dict[str, tuple[tuple[int, str, Decoder], ...]] = {}

    def split(self, messages: Sequence[Message]) -> list[list[Routed]]:
        """Per router, the ``messages`` it routes (in delivery order) with pattern and decoder."""
        out: list[list[Routed]] = [[] for _ in self.routers]
        for message in messages:
            takers = self._takers.get(message.key)
            if takers is None:
                takers = self._takers[message.key] = self._find_takers(message.key)
            for index, pattern, decoder in takers:
                out[index].append((message, pattern, decoder))
        return out

    def _find_takers(self, key: str) -> tuple[tuple[int, str, Decoder], ...]:
        hits = ((index, router.route(key)) for index, router in enumerate(self.routers))
        return tuple((index, *hit) for index, hit in hits if hit is not None)


def subscriptions_of(subscribes: Sequence[str] | Mapping[str, Decoder]) -> dict[str, Decoder]:
    """A participant's ``subscribes`` as a pattern -> decoder mapping."""
    if isinstance(subscribes, Mapping):
        return dict(subscribes)
    return {pattern: None for pattern in subscribes}
