"""MAVLink 2 framing over memory: pymavlink's ``common`` dialect, no sockets, no clock.

Every skyground MAVLink party (vehicle endpoint, mission client, test ground station)
packs through a :class:`MavCodec` and parses with :func:`parse_datagram`; none packs
frames by hand.
"""

from __future__ import annotations

import logging
from collections.abc import Collection, Sequence
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mavlink

log = logging.getLogger(__name__)


class FrameSink:
    """File-like object pymavlink writes to: one complete packed frame per ``write``."""

    def __init__(self) -> None:
        self.frames: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.frames.append(bytes(data))


class MavCodec:
    """Packs messages as ``system_id``/``component_id`` and parses what comes back.

    Parameters
    ----------
    system_id, component_id : int
        Sender ids written into every frame.

    Attributes
    ----------
    mav : pymavlink MAVLink
        The packer (sequence numbers, optional signing state); also parses, robustly.
    """

    def __init__(self, system_id: int, component_id: int) -> None:
        self._sink = FrameSink()
        self.mav = mavlink.MAVLink(self._sink, system_id, component_id)
        self.mav.robust_parsing = True

    def send(self, msg: mavlink.MAVLink_message) -> None:
        """Pack ``msg`` into the outbox (sequence number advanced)."""
        self.mav.send(msg)

    def pack(self, msg: mavlink.MAVLink_message) -> bytes:
        """One packed frame of ``msg``, not kept in the outbox."""
        self.mav.send(msg)
        return self._sink.frames.pop()

    def take(self) -> list[bytes]:
        """The frames packed since the last call, one complete frame each."""
        frames, self._sink.frames = self._sink.frames, []
        return frames


def new_parser() -> mavlink.MAVLink:
    """A receive-only parser that turns bad frames into BAD_DATA instead of raising."""
    parser = mavlink.MAVLink(None, 0, 0)
    parser.robust_parsing = True
    return parser


class Datagram(NamedTuple):
    """What :func:`parse_datagram` found in one datagram or bus sample."""

    messages: list[mavlink.MAVLink_message]
    truncated: bool  # it ended in a partial frame (dropped)
    failed: bool  # pymavlink raised; nothing of it was decoded


def select_frames(data: bytes, message_ids: Collection[int]) -> bytes:
    """The frames of ``data`` whose message id is in ``message_ids``, read from the MAVLink 2
    headers alone (nothing decoded: the parser checks what is kept).

    A reader that acts on a few message types skips the others before pymavlink decodes
    them. ``data`` not being whole MAVLink 2 frames end to end (a v1 frame, a stray byte, a
    frame cut short) comes back whole, for the parser to resynchronise as it always does.
    """
    kept, start, end = [], 0, len(data)
    while start < end:
        if data[start] != mavlink.PROTOCOL_MARKER_V2 or start + mavlink.HEADER_LEN_V2 > end:
            return data
        length, incompat = data[start + 1], data[start + 2]
        stop = (start + mavlink.HEADER_LEN_V2 + length + 2
                + (mavlink.MAVLINK_SIGNATURE_BLOCK_LEN if incompat & mavlink.MAVLINK_IFLAG_SIGNED else 0))
        if stop > end:
            return data
        if int.from_bytes(data[start + 7:start + 10], "little") in message_ids:
            kept.append(data[start:stop])
        start = stop
    return b"".join(kept)


def parse_datagram(parser: mavlink.MAVLink, data: bytes) -> Datagram:
    """The messages of one datagram or bus sample; never raises on bad bytes.

    Datagrams and bus samples carry whole frames, so a trailing partial frame is dropped
    (keeping it would let one bad datagram corrupt the next). BAD_DATA entries are
    returned too: callers count them.
    """
    try:
        messages, failed = parser.parse_buffer(bytes(data)) or [], False
    except Exception:  # pymavlink raises odd errors on pathological input
        log.exception("parser failure on %d bytes", len(data))
        messages, failed = [], True
    truncated = parser.buf_len() > 0
    parser.buf, parser.buf_index = bytearray(), 0
    parser.expected_length = mavlink.HEADER_LEN_V1 + 2
    return Datagram(messages, truncated, failed)


def command_long(target_system: int, target_component: int, command: int, params: Sequence[float],
                 confirmation: int = 0) -> mavlink.MAVLink_command_long_message:
    """COMMAND_LONG with up to seven params (missing ones 0)."""
    if len(params) > 7:
        raise ValueError(f"COMMAND_LONG takes at most 7 params, got {len(params)}")
    p = [float(v) for v in params] + [0.0] * (7 - len(params))
    return mavlink.MAVLink_command_long_message(target_system, target_component, command,
                                                confirmation, *p)
