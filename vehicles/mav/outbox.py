"""What leaves a vehicle endpoint: its frame counters and the outgoing-message port.

Handlers are given an :class:`Outbox` (send a message, say a STATUSTEXT, count a
refusal) instead of the endpoint they serve.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol

from pymavlink.dialects.v20 import common as mavlink


@dataclasses.dataclass
class EndpointCounters:
    """Frame accounting for summary.json (all counts since construction)."""

    frames_received: int = 0
    frames_handled: int = 0
    bad_crc: int = 0
    bad_frames: int = 0
    truncated: int = 0
    unknown_messages: int = 0
    other_target: int = 0
    rejected_setpoints: int = 0
    rejected_commands: int = 0
    rejected_params: int = 0
    unsigned_refused: int = 0
    bad_signature_refused: int = 0
    failsafes: int = 0
    frames_sent: int = 0
    internal_errors: int = 0


class Outbox(Protocol):
    """The outgoing side a handler may use."""

    counters: EndpointCounters

    def send(self, msg: mavlink.MAVLink_message) -> None:
        """Queue one message."""

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (chunked when long)."""


STATUSTEXT_CHUNK = 50  # characters of one STATUSTEXT


def statustext_messages(severity: int, text: str, chunk_id: int) -> list[mavlink.MAVLink_message]:
    """STATUSTEXT messages carrying ``text``; a text over 50 characters goes in MAVLink 2 chunks.

    A short text is one message with id 0; a long one is cut into 50-character chunks
    sharing the nonzero ``chunk_id``, chunk_seq counting from 0, the last chunk shorter
    than 50 (an empty one follows when the text fills its chunks exactly), as PX4 sends them.
    """
    data = text.encode("ascii", "replace")
    if len(data) <= STATUSTEXT_CHUNK:
        return [mavlink.MAVLink_statustext_message(severity, data, 0, 0)]
    chunks = [data[i:i + STATUSTEXT_CHUNK] for i in range(0, len(data), STATUSTEXT_CHUNK)]
    if len(chunks[-1]) == STATUSTEXT_CHUNK:
        chunks.append(b"")
    return [mavlink.MAVLink_statustext_message(severity, chunk, chunk_id, seq) for seq, chunk in enumerate(chunks)]
