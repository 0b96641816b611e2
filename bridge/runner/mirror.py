"""Copies of the data messages on their own keys, for read-only observers."""

from __future__ import annotations

import zenoh

from bridge.connection import direct
from bridge.schemas.keys import RunKeys


class Mirror:
    """Best-effort copy of data messages on ``sg/<run>/<key>`` for read-only observers.

    Puts happen only while someone matches and use congestion control DROP, so observers
    can never slow the clock. Who matches is tracked by zenoh matching listeners, so a step
    with no observer costs one membership test per message.
    """

    def __init__(self, session: zenoh.Session, keys: RunKeys) -> None:
        self._session = session
        self._keys = keys
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._listeners: list = []
        self._matching: set[str] = set()  # keys with an observer now (updated by zenoh)

    def put(self, outbox: list[tuple[int, str, bytes]]) -> None:
        """Mirror one step's ``(seq, key, payload)`` messages."""
        for _, key, payload in outbox:
            publisher = self._publishers.get(key) or self._declare(key)
            if key in self._matching:
                publisher.put(payload)

    def _declare(self, key: str) -> zenoh.Publisher:
        publisher = self._session.declare_publisher(
            self._keys.data(key), congestion_control=zenoh.CongestionControl.DROP
        )
        self._publishers[key] = publisher

        def on_matching(status, key=key) -> None:
            if status.matching:
                self._matching.add(key)
            else:
                self._matching.discard(key)

        self._listeners.append(publisher.declare_matching_listener(direct(on_matching)))
        if publisher.matching_status.matching:
            self._matching.add(key)
        return publisher
