"""``net/...`` and ``mission/<node>/gimbal``: what the channel service publishes and carries.

One definition per topic, like PX4's ``msg/`` (docs/architecture.md, "Keys"). Every payload starts
with the schema ``VERSION`` byte and a topic tag, so a message decoded with the wrong
schema fails loudly. Little-endian ``struct`` layouts; node names are UTF-8 with a u8
length (at most 255 bytes). Powers in dBW (the dissertation's "dB"), angles in rad,
times in µs of simulated time.

========================  ==========================================  ===============
key                       payload                                     publisher
========================  ==========================================  ===============
``net/rss/<node>``        :class:`RssReport` (whole neighbour table)  channel service
``net/optical/<tx>/<rx>`` :class:`OpticalReport`                      channel service
``net/graph``             :class:`GraphReport` (3.22)-(3.24)          channel service
``net/tx/<node>``         :class:`PayloadTx` (mission -> channel)     mission of node
``net/rx/<node>``         :class:`PayloadRx` (channel -> mission)     channel service
``mission/<node>/gimbal`` :class:`GimbalReport` (pan/tilt, (4.28))    mission of node
========================  ==========================================  ===============
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from bridge.schemas.clock import SchemaError
# the keys of these topics are built in bridge.schemas.keys with every other key
from bridge.schemas.keys import GRAPH_KEY, gimbal_key, optical_key, rss_key, rx_key, tx_key  # noqa: F401

VERSION = 1
BROADCAST = "*"


class Tag(IntEnum):
    """Topic tag, the second byte of every payload."""

    RSS = 1
    OPTICAL = 2
    GRAPH = 3
    TX = 4
    RX = 5
    GIMBAL = 6


class Medium(IntEnum):
    """Physical layer a payload travels on."""

    RF = 0
    OPTICAL = 1


_HEAD = struct.Struct("<BB")


def _head(tag: Tag) -> bytes:
    return _HEAD.pack(VERSION, int(tag))


class _Reader:
    """Sequential reader that turns every short or malformed buffer into SchemaError."""

    def __init__(self, data: bytes, tag: Tag) -> None:
        self.view, self.offset = memoryview(data), 0
        version, got = self.unpack(_HEAD)
        if version != VERSION:
            raise SchemaError(f"{tag.name} message has schema version {version}, expected {VERSION}")
        if got != tag:
            raise SchemaError(f"expected a {tag.name} message, got tag {got}")

    def unpack(self, layout: struct.Struct) -> tuple:
        try:
            values = layout.unpack_from(self.view, self.offset)
        except struct.error as exc:
            raise SchemaError(f"truncated net message: {exc}") from exc
        self.offset += layout.size
        return values

    def raw(self, n: int) -> bytes:
        if self.offset + n > len(self.view):
            raise SchemaError("truncated net message")
        out = bytes(self.view[self.offset:self.offset + n])
        self.offset += n
        return out

    def name(self) -> str:
        (n,) = self.unpack(_U8)
        try:
            return self.raw(n).decode()
        except UnicodeDecodeError as exc:
            raise SchemaError(f"node name is not UTF-8: {exc}") from exc

    def names(self) -> tuple[str, ...]:
        (n,) = self.unpack(_U16)
        return tuple(self.name() for _ in range(n))

    def array(self, dtype: str, shape: tuple[int, ...]) -> np.ndarray:
        dt = np.dtype(dtype)
        count = math.prod(shape)
        return np.frombuffer(self.raw(count * dt.itemsize), dtype=dt).reshape(shape).copy()

    def end(self) -> None:
        if self.offset != len(self.view):
            raise SchemaError(f"{len(self.view) - self.offset} stray bytes after net message")


_U8, _U16 = struct.Struct("<B"), struct.Struct("<H")


def _name(name: str) -> bytes:
    raw = name.encode()
    if len(raw) > 255:
        raise ValueError(f"node name {name!r} longer than 255 bytes")
    return _U8.pack(len(raw)) + raw


def _names(names: tuple[str, ...]) -> bytes:
    return _U16.pack(len(names)) + b"".join(_name(n) for n in names)


def _arrays_equal(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=True))


_RSS = struct.Struct("<QBfB")  # t_us, antennas, aggregate, aggregate antenna


@dataclass(frozen=True, eq=False)
class RssReport:
    """``net/rss/<node>``: what the radio of ``node`` measured during a step.

    Attributes
    ----------
    t_us : int
        Simulated time of the body poses the measurement holds for, µs.
    node : str
        Receiving node.
    neighbours : tuple of str
        Transmitting nodes reported, length M (every other radio on the air).
    rss_per_antenna : ndarray
        RSS at each receive antenna from each neighbour, dBW, float32, shape (M, A),
        A = 4 arm antennas (Fig. 3.4) or 1 omnidirectional antenna, (3.16)-(3.18).
    pair_rss : ndarray
        RSS_{n_i,n_j} after selection diversity, dBW, float32, shape (M,), (3.20)-(3.21).
    best_antenna : ndarray
        0-based antenna giving ``pair_rss``, uint8, shape (M,) (A_{r_j} - 1 of (3.21)).
    connected : ndarray
        C_ij of (3.22) for each neighbour, bool, shape (M,).
    aggregate_per_antenna : ndarray
        Aggregate RSS per antenna, dBW, float32, shape (A,), (3.19)/(3.27).
    aggregate : float
        Aggregate RSS after diversity, dBW, (3.28).
    aggregate_antenna : int
        0-based antenna giving ``aggregate``.
    """

    t_us: int
    node: str
    neighbours: tuple[str, ...]
    rss_per_antenna: np.ndarray
    pair_rss: np.ndarray
    best_antenna: np.ndarray
    connected: np.ndarray
    aggregate_per_antenna: np.ndarray
    aggregate: float
    aggregate_antenna: int

    @property
    def n_antennas(self) -> int:
        return int(self.aggregate_per_antenna.shape[0])

    def rss_from(self, neighbour: str) -> float:
        """RSS_{node, neighbour} after diversity, dBW (``-inf`` if not heard)."""
        if neighbour not in self.neighbours:
            return float("-inf")
        return float(self.pair_rss[self.neighbours.index(neighbour)])

    def encode(self) -> bytes:
        m, a = len(self.neighbours), int(np.shape(self.aggregate_per_antenna)[0])
        return b"".join((
            _head(Tag.RSS), _RSS.pack(self.t_us, a, float(self.aggregate), self.aggregate_antenna),
            _name(self.node), _names(tuple(self.neighbours)),
            np.asarray(self.aggregate_per_antenna, "<f4").reshape(a).tobytes(),
            np.asarray(self.rss_per_antenna, "<f4").reshape(m, a).tobytes(),
            np.asarray(self.pair_rss, "<f4").reshape(m).tobytes(),
            np.asarray(self.best_antenna, "u1").reshape(m).tobytes(),
            np.asarray(self.connected, "u1").reshape(m).tobytes(),
        ))

    @classmethod
    def decode(cls, data: bytes) -> RssReport:
        r = _Reader(data, Tag.RSS)
        t_us, a, aggregate, aggregate_antenna = r.unpack(_RSS)
        node, neighbours = r.name(), r.names()
        m = len(neighbours)
        agg_k = r.array("<f4", (a,))
        per_antenna = r.array("<f4", (m, a))
        pair = r.array("<f4", (m,))
        best = r.array("u1", (m,))
        connected = r.array("u1", (m,)).astype(bool)
        r.end()
        return cls(t_us, node, neighbours, per_antenna, pair, best, connected, agg_k,
                   float(np.float32(aggregate)), aggregate_antenna)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RssReport):
            return NotImplemented
        return (self.encode() == other.encode())


_OPTICAL = struct.Struct("<Q7dB")


@dataclass(frozen=True)
class OpticalReport:
    """``net/optical/<tx>/<rx>``: the optical link from ``tx`` to ``rx`` during a step.

    Attributes
    ----------
    t_us : int
        Simulated time of the poses, µs.
    tx, rx : str
        Transmitting and receiving node.
    distance_m : float
        d, m, Fig. 4.1(b).
    phi_rad, psi_rad : float
        Pointing error of the source and incidence angle at the detector, rad.
    power_w : float
        Received optical power, W, (4.4) (0 outside the FOV).
    strength_db : float
        Optical signal strength, dBW, (4.37) (``-inf`` without light).
    snr_db : float
        Electrical SNR at the link's minimum operating rate B_min, dB, (4.8).
    bit_rate_bps : float
        Bit rate reaching the target BER, bit/s, (4.9).
    in_cone : bool
        Transmitter inside the receiver's connectivity cone for B_min, phi_max, Alg. 4.3.
    link : bool
        The link carries payloads this step (bit rate >= B_min).
    """

    t_us: int
    tx: str
    rx: str
    distance_m: float
    phi_rad: float
    psi_rad: float
    power_w: float
    strength_db: float
    snr_db: float
    bit_rate_bps: float
    in_cone: bool
    link: bool

    def encode(self) -> bytes:
        flags = int(self.in_cone) | (2 * int(self.link))
        return b"".join((_head(Tag.OPTICAL), _OPTICAL.pack(
            self.t_us, self.distance_m, self.phi_rad, self.psi_rad, self.power_w,
            self.strength_db, self.snr_db, self.bit_rate_bps, flags), _name(self.tx), _name(self.rx)))

    @classmethod
    def decode(cls, data: bytes) -> OpticalReport:
        r = _Reader(data, Tag.OPTICAL)
        t_us, d, phi, psi, power, strength, snr, rate, flags = r.unpack(_OPTICAL)
        tx, rx = r.name(), r.name()
        r.end()
        return cls(t_us, tx, rx, d, phi, psi, power, strength, snr, rate,
                   bool(flags & 1), bool(flags & 2))


_GRAPH = struct.Struct("<QIdH")  # t_us, rank, index, components


@dataclass(frozen=True, eq=False)
class GraphReport:
    """``net/graph``: the RF connectivity graph of a step, (3.22)-(3.24).

    Attributes
    ----------
    t_us : int
        Simulated time of the poses, µs.
    nodes : tuple of str
        Radios in index order, length N.
    matrix : ndarray
        Connectivity matrix C, uint8, shape (N, N), symmetric, zero diagonal, (3.22).
    rank : int
        rank(L).
    index : float
        Relative connectivity index c = rank(L) / (N - 1), (3.24).
    labels : ndarray
        Component of each node (its smallest member's index), uint16, shape (N,).
    n_components : int
    """

    t_us: int
    nodes: tuple[str, ...]
    matrix: np.ndarray
    rank: int
    index: float
    labels: np.ndarray
    n_components: int

    @property
    def laplacian(self) -> np.ndarray:
        """L = diag(delta_i) - C, int64, shape (N, N), (3.23); derived, not carried."""
        c = self.matrix.astype(np.int64)
        return np.diag(c.sum(axis=1)) - c

    def encode(self) -> bytes:
        n = len(self.nodes)
        return b"".join((
            _head(Tag.GRAPH), _GRAPH.pack(self.t_us, self.rank, self.index, self.n_components),
            _names(tuple(self.nodes)), np.asarray(self.matrix, "u1").reshape(n, n).tobytes(),
            np.asarray(self.labels, "<u2").reshape(n).tobytes(),
        ))

    @classmethod
    def decode(cls, data: bytes) -> GraphReport:
        r = _Reader(data, Tag.GRAPH)
        t_us, rank, index, n_components = r.unpack(_GRAPH)
        nodes = r.names()
        n = len(nodes)
        matrix, labels = r.array("u1", (n, n)), r.array("<u2", (n,))
        r.end()
        return cls(t_us, nodes, matrix, rank, index, labels, n_components)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GraphReport):
            return NotImplemented
        return self.encode() == other.encode()


_TX = struct.Struct("<QBBQ")  # message id, medium, reliable, size


@dataclass(frozen=True)
class PayloadTx:
    """``net/tx/<node>``: a mission hands its radio a payload to send.

    Attributes
    ----------
    message_id : int
        Chosen by the sender, echoed in :class:`PayloadRx`.
    dst : str
        Destination node, or :data:`BROADCAST` (one hop to every current neighbour).
    medium : Medium
    payload : bytes
    size_bytes : int
        Size on the link, bytes; 0 means ``len(payload)``. A larger value stands for bulk
        data not worth copying through the bus (it must be >= ``len(payload)``).
    reliable : bool
        False: lost with the link's packet error rate (optical) instead of retransmitted.
    """

    message_id: int
    dst: str
    medium: Medium
    payload: bytes
    size_bytes: int = 0
    reliable: bool = True

    @property
    def link_bytes(self) -> int:
        return self.size_bytes or len(self.payload)

    def encode(self) -> bytes:
        if self.size_bytes and self.size_bytes < len(self.payload):
            raise ValueError("size_bytes smaller than the payload")
        return b"".join((_head(Tag.TX), _TX.pack(self.message_id, int(self.medium),
                         int(self.reliable), self.size_bytes), _name(self.dst), self.payload))

    @classmethod
    def decode(cls, data: bytes) -> PayloadTx:
        r = _Reader(data, Tag.TX)
        message_id, medium, reliable, size = r.unpack(_TX)
        dst = r.name()
        payload = r.raw(len(r.view) - r.offset)
        try:
            medium = Medium(medium)
        except ValueError as exc:
            raise SchemaError(f"unknown medium {medium}") from exc
        if size and size < len(payload):
            raise SchemaError("size_bytes smaller than the payload")
        return cls(message_id, dst, medium, payload, size, bool(reliable))


_RX = struct.Struct("<QBBQQQ")  # id, medium, hops, size, sent, delivered


@dataclass(frozen=True)
class PayloadRx:
    """``net/rx/<node>``: a payload the channel delivered to ``dst``.

    Attributes
    ----------
    message_id : int
        The sender's id.
    src, dst : str
        Original sender and receiving node.
    medium : Medium
    hops : int
        Links traversed (1 direct, 2 through one relay, ...).
    size_bytes : int
        Size on the link, bytes.
    sent_t_us : int
        When the channel took the payload (end of the step it was published in), µs.
    delivered_t_us : int
        End of the step in which its last byte crossed the last hop, µs.
    payload : bytes
    """

    message_id: int
    src: str
    dst: str
    medium: Medium
    hops: int
    size_bytes: int
    sent_t_us: int
    delivered_t_us: int
    payload: bytes

    def encode(self) -> bytes:
        return b"".join((_head(Tag.RX), _RX.pack(self.message_id, int(self.medium), self.hops,
                         self.size_bytes, self.sent_t_us, self.delivered_t_us),
                         _name(self.src), _name(self.dst), self.payload))

    @classmethod
    def decode(cls, data: bytes) -> PayloadRx:
        r = _Reader(data, Tag.RX)
        message_id, medium, hops, size, sent, delivered = r.unpack(_RX)
        src, dst = r.name(), r.name()
        payload = r.raw(len(r.view) - r.offset)
        try:
            medium = Medium(medium)
        except ValueError as exc:
            raise SchemaError(f"unknown medium {medium}") from exc
        return cls(message_id, src, dst, medium, hops, size, sent, delivered, payload)


_GIMBAL = struct.Struct("<QddB")


class GimbalFrame(IntEnum):
    """Frame of the pan/tilt angles: world (stabilised gimbal, as (4.28)) or body."""

    WORLD = 0
    BODY = 1


@dataclass(frozen=True)
class GimbalReport:
    """``mission/<node>/gimbal``: where the node's optical transmitter points.

    Attributes
    ----------
    t_us : int
        Simulated time the angles hold from, µs.
    pan_rad : float
        Azimuth from +x about +z, rad, (4.28).
    tilt_rad : float
        Depression below the horizontal, rad (pi/2 looks straight down), (4.28).
    frame : GimbalFrame
    """

    t_us: int
    pan_rad: float
    tilt_rad: float
    frame: GimbalFrame = GimbalFrame.WORLD

    def encode(self) -> bytes:
        return _head(Tag.GIMBAL) + _GIMBAL.pack(self.t_us, self.pan_rad, self.tilt_rad, int(self.frame))

    @classmethod
    def decode(cls, data: bytes) -> GimbalReport:
        r = _Reader(data, Tag.GIMBAL)
        t_us, pan, tilt, frame = r.unpack(_GIMBAL)
        r.end()
        try:
            return cls(t_us, pan, tilt, GimbalFrame(frame))
        except ValueError as exc:
            raise SchemaError(f"unknown gimbal frame {frame}") from exc


def encode_rss_batch(t_us: int, names: tuple[str, ...], active: np.ndarray, antennas: np.ndarray,
                     rss_per_antenna: np.ndarray, pair_rss: np.ndarray, best_antenna: np.ndarray,
                     connected: np.ndarray, aggregate_per_antenna: np.ndarray,
                     aggregate: np.ndarray) -> list[bytes]:
    """The :class:`RssReport` payloads of every active node at once (byte-identical).

    Each active node reports every other active node. Arrays are all-node, indexed
    ``[rx, tx, antenna]`` as in :class:`channel.measurement.RfMeasurement`; ``antennas``
    (N,) is 4 or 1 per node; ``active`` the indices of the nodes on the air, increasing.

    Every table is gathered and serialised once for all receivers (one ``tobytes`` per
    field and antenna count); each payload is then a join of memoryview slices of those
    buffers, the receiver's own entry cut out, so no per-neighbour or per-field numpy
    work remains in the per-node loop.
    """
    act = np.asarray(active, dtype=np.intp)
    m = act.size
    encoded = [_name(names[i]) for i in act]
    offsets = np.concatenate([[0], np.cumsum([len(e) for e in encoded], dtype=np.int64)]).tolist()
    all_names = memoryview(b"".join(encoded))
    head = _head(Tag.RSS)
    count = _U16.pack(max(m - 1, 0))
    grid = np.ix_(act, act)
    per_antenna = np.asarray(rss_per_antenna)[grid]
    a_of = np.asarray(antennas)[act].astype(np.intp)
    blobs = {int(a): memoryview(np.ascontiguousarray(per_antenna[..., :a], "<f4").tobytes())
             for a in np.unique(a_of)}
    pair = memoryview(np.ascontiguousarray(np.asarray(pair_rss)[grid], "<f4").tobytes())
    best = memoryview(np.asarray(best_antenna)[grid].astype("u1").tobytes())
    conn = memoryview(np.asarray(connected)[grid].astype("u1").tobytes())
    agg_k = np.asarray(aggregate_per_antenna, "<f4")[act]
    agg_blob, agg_stride = memoryview(agg_k.tobytes()), 4 * agg_k.shape[1]
    # argmax over each node's own antennas: slots beyond A masked with -inf (A = 0 -> 0)
    beyond = np.arange(agg_k.shape[1])[None, :] >= a_of[:, None]
    arg = np.where(beyond, np.float32(-np.inf), agg_k).argmax(axis=1).tolist()
    aggregate_row = np.asarray(aggregate, dtype=float)[act].tolist()
    out = []
    for p, a in enumerate(a_of.tolist()):
        row, cell = p * m, 4 * a
        blob = blobs[a]
        out.append(b"".join((
            head, _RSS.pack(t_us, a, aggregate_row[p], arg[p]),
            encoded[p], count, all_names[:offsets[p]], all_names[offsets[p + 1]:],
            agg_blob[agg_stride * p:agg_stride * p + cell],
            blob[row * cell:(row + p) * cell], blob[(row + p + 1) * cell:(row + m) * cell],
            pair[4 * row:4 * (row + p)], pair[4 * (row + p + 1):4 * (row + m)],
            best[row:row + p], best[row + p + 1:row + m],
            conn[row:row + p], conn[row + p + 1:row + m],
        )))
    return out
