"""Delivering the mule's data to the base station over RF: the chunks, their acknowledgements.

The mule carries the bytes it uploaded from the sensor (Sec. 4.3) home and hands them to
its RF radio (``net/tx/<mule>``, :attr:`bridge.schemas.net.Medium.RF`) as reliable chunks
for the base node; the channel service carries them at the RF link's rate
(``rf_rate_bps``, 250 kbit/s by default) over the links of (3.22) and delivers them on
``net/rx/<base>``. The base (:mod:`mission.datamule.base_station`) answers each chunk with
a small RF acknowledgement. Wire format, beside the optical upload's of
:mod:`mission.datamule.datamule_sensor`:

* chunk: ``b"DMDLV"`` + (index, chunk count, total bytes) as ``<IIQ``, on the link
  ``size_bytes`` long (the bulk is not copied through the bus);
* acknowledgement: ``b"DMACK"`` + index as ``<I``.

:class:`DeliverySender` is the mule's side: it hands the chunks to the radio only while its
radio table reports the base as a connected neighbour ("in range", C_ij of (3.22)), and,
once in range, hands every unacknowledged chunk again after ``retry_s`` without a new
acknowledgement (the channel drops a payload that waits ``ttl_steps`` without a route).
The base counts each chunk once, so a chunk sent twice is harmless.
"""

from __future__ import annotations

import struct

from bridge.schemas.net import Medium, PayloadRx, PayloadTx

DELIVER = b"DMDLV"
ACK = b"DMACK"
_CHUNK = struct.Struct("<IIQ")   # index, chunk count, total bytes
_ACK = struct.Struct("<I")       # index acknowledged


def encode_chunk(index: int, count: int, total: int) -> bytes:
    return DELIVER + _CHUNK.pack(index, count, total)


def decode_chunk(payload: bytes) -> tuple[int, int, int] | None:
    """(index, count, total) of a delivery chunk, or None when the payload is not one."""
    if not payload.startswith(DELIVER) or len(payload) != len(DELIVER) + _CHUNK.size:
        return None
    return _CHUNK.unpack_from(payload, len(DELIVER))


def encode_ack(index: int) -> bytes:
    return ACK + _ACK.pack(index)


def decode_ack(payload: bytes) -> int | None:
    """The chunk index an acknowledgement names, or None when the payload is not one."""
    if not payload.startswith(ACK) or len(payload) != len(ACK) + _ACK.size:
        return None
    return _ACK.unpack_from(payload, len(ACK))[0]


class DeliverySender:
    """The mule's delivery of ``total_bytes`` to ``base`` in ``chunk_bytes`` chunks (module docstring).

    Attributes
    ----------
    acked : set of int
        Chunks the base acknowledged.
    first_sent_us, delivered_us : int or None
        When the first chunk went to the radio; when the last acknowledgement arrived.
    bytes_acked : int
        Bytes of the acknowledged chunks.
    handed : int
        Chunks handed to the radio, repetitions included.
    """

    def __init__(self, base: str, total_bytes: int, chunk_bytes: int, retry_s: float) -> None:
        self.base, self.total, self.chunk_bytes = base, total_bytes, chunk_bytes
        self.count = -(-total_bytes // chunk_bytes)
        self.retry_us = round(retry_s * 1e6)
        self.acked: set[int] = set()
        self.bytes_acked = 0
        self.handed = 0
        self.first_sent_us: int | None = None
        self.delivered_us: int | None = None
        self._last_hand_us: int | None = None
        self._last_progress_us = 0

    @property
    def complete(self) -> bool:
        return len(self.acked) == self.count

    def size(self, index: int) -> int:
        return min(self.chunk_bytes, self.total - index * self.chunk_bytes)

    def receive(self, rx: PayloadRx, t_us: int) -> None:
        """Count an acknowledgement from the base (other payloads are ignored)."""
        index = decode_ack(rx.payload) if rx.src == self.base else None
        if index is None or index >= self.count or index in self.acked:
            return
        self.acked.add(index)
        self.bytes_acked += self.size(index)
        self._last_progress_us = t_us
        if self.complete:
            self.delivered_us = rx.delivered_t_us

    def send(self, t_us: int, in_range: bool, first_message_id: int) -> list[PayloadTx]:
        """The chunks to hand the radio this step (ids from ``first_message_id`` on)."""
        if self.complete or not in_range:
            return []
        if self._last_hand_us is not None and t_us - max(self._last_hand_us, self._last_progress_us) < self.retry_us:
            return []
        out = [PayloadTx(first_message_id + k, self.base, Medium.RF, encode_chunk(i, self.count, self.total),
                         size_bytes=self.size(i))
               for k, i in enumerate(i for i in range(self.count) if i not in self.acked)]
        self.handed += len(out)
        self._last_hand_us = t_us
        if self.first_sent_us is None:
            self.first_sent_us = t_us
        return out
