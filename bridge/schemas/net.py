"""``net/...`` and ``mission/<node>/gimbal``: what the channel service publishes and carries.

One definition per topic, like PX4's ``msg/`` (docs/architecture.md, "Keys"), each declared
once through :mod:`bridge.schemas.codec`: every payload starts with the schema ``VERSION``
byte and a topic tag, so a message decoded with the wrong schema fails loudly, then its
fields in the declared wire order, little-endian; node names are UTF-8 with a u8 length
(at most 255 bytes). Powers in dBW (the dissertation's "dB"), angles in rad, times in µs of
simulated time.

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

import struct
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from bridge.schemas.codec import (
    BIT, BOOL, F32, F64, U8, U16, U32, U64, Array, Enum, Flags, Length, Rest, Text, TextList, encode_text, payload,
    wire,
)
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


class GimbalFrame(IntEnum):
    """Frame of the pan/tilt angles: world (stabilised gimbal, as (4.28)) or body."""

    WORLD = 0
    BODY = 1


@payload(VERSION, Tag.RSS, "RSS", order=(
    "t_us", "n_antennas", "aggregate", "aggregate_antenna", "node", "neighbours", "aggregate_per_antenna",
    "rss_per_antenna", "pair_rss", "best_antenna", "connected"))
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
        Transmitting nodes reported, length M: every other radio on the air, or with the
        sensitivity cutoff (docs/channel.md decision 22) those within its reach; a node
        not listed is not heard (``-inf``, no link).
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
    n_antennas : int
        A, carried in the header.
    """

    t_us: int = wire(U64)
    node: str = wire(Text())
    neighbours: tuple[str, ...] = wire(TextList())
    rss_per_antenna: np.ndarray = wire(Array("<f4", ("neighbours", "n_antennas")))
    pair_rss: np.ndarray = wire(Array("<f4", ("neighbours",)))
    best_antenna: np.ndarray = wire(Array("u1", ("neighbours",)))
    connected: np.ndarray = wire(Array("u1", ("neighbours",), as_type=bool))
    aggregate_per_antenna: np.ndarray = wire(Array("<f4", ("n_antennas",)))
    aggregate: float = wire(F32)
    aggregate_antenna: int = wire(U8)
    n_antennas = Length(U8, of="aggregate_per_antenna")

    def rss_from(self, neighbour: str) -> float:
        """RSS_{node, neighbour} after diversity, dBW (``-inf`` if not heard)."""
        if neighbour not in self.neighbours:
            return float("-inf")
        return float(self.pair_rss[self.neighbours.index(neighbour)])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RssReport):
            return NotImplemented
        return self.encode() == other.encode()


@payload(VERSION, Tag.OPTICAL, "OPTICAL", order=(
    "t_us", "distance_m", "phi_rad", "psi_rad", "power_w", "strength_db", "snr_db", "bit_rate_bps", "flags",
    "tx", "rx"))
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

    t_us: int = wire(U64)
    tx: str = wire(Text())
    rx: str = wire(Text())
    distance_m: float = wire(F64)
    phi_rad: float = wire(F64)
    psi_rad: float = wire(F64)
    power_w: float = wire(F64)
    strength_db: float = wire(F64)
    snr_db: float = wire(F64)
    bit_rate_bps: float = wire(F64)
    in_cone: bool = wire(BIT)
    link: bool = wire(BIT)
    flags = Flags(in_cone=1, link=2)


@payload(VERSION, Tag.GRAPH, "GRAPH",
         order=("t_us", "rank", "index", "n_components", "nodes", "matrix", "labels"))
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

    t_us: int = wire(U64)
    nodes: tuple[str, ...] = wire(TextList())
    matrix: np.ndarray = wire(Array("u1", ("nodes", "nodes")))
    rank: int = wire(U32)
    index: float = wire(F64)
    labels: np.ndarray = wire(Array("<u2", ("nodes",)))
    n_components: int = wire(U16)

    @property
    def laplacian(self) -> np.ndarray:
        """L = diag(delta_i) - C, int64, shape (N, N), (3.23); derived, not carried."""
        c = self.matrix.astype(np.int64)
        return np.diag(c.sum(axis=1)) - c

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GraphReport):
            return NotImplemented
        return self.encode() == other.encode()


def _check_size(tx: PayloadTx) -> None:
    if tx.size_bytes and tx.size_bytes < len(tx.payload):
        raise ValueError("size_bytes smaller than the payload")


@payload(VERSION, Tag.TX, "TX", order=("message_id", "medium", "reliable", "size_bytes", "dst", "payload"),
         validate=_check_size)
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

    message_id: int = wire(U64)
    dst: str = wire(Text())
    medium: Medium = wire(Enum(Medium, "medium"))
    payload: bytes = wire(Rest())
    size_bytes: int = wire(U64, default=0)
    reliable: bool = wire(BOOL, default=True)

    @property
    def link_bytes(self) -> int:
        return self.size_bytes or len(self.payload)


@payload(VERSION, Tag.RX, "RX", order=(
    "message_id", "medium", "hops", "size_bytes", "sent_t_us", "delivered_t_us", "src", "dst", "payload"))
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

    message_id: int = wire(U64)
    src: str = wire(Text())
    dst: str = wire(Text())
    medium: Medium = wire(Enum(Medium, "medium"))
    hops: int = wire(U8)
    size_bytes: int = wire(U64)
    sent_t_us: int = wire(U64)
    delivered_t_us: int = wire(U64)
    payload: bytes = wire(Rest())


@payload(VERSION, Tag.GIMBAL, "GIMBAL")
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

    t_us: int = wire(U64)
    pan_rad: float = wire(F64)
    tilt_rad: float = wire(F64)
    frame: GimbalFrame = wire(Enum(GimbalFrame, "gimbal frame"), default=GimbalFrame.WORLD)


_COUNT = struct.Struct("<H")

def encode_rss_batch(t_us: int, names: tuple[str, ...], active: np.ndarray, antennas: np.ndarray,
                     rss_per_antenna: np.ndarray, pair_rss: np.ndarray, best_antenna: np.ndarray,
                     connected: np.ndarray, aggregate_per_antenna: np.ndarray,
                     aggregate: np.ndarray, heard: np.ndarray | None = None) -> list[bytes]:
    """The :class:`RssReport` payloads of every active node at once (byte-identical).

    Each active node reports every other active node, or, with ``heard`` (N, N) bool
    ``[rx, tx]``, only the active nodes it hears (the pairs the sensitivity cutoff
    evaluates, docs/channel.md decision 22). Arrays are all-node, indexed
    ``[rx, tx, antenna]`` as in :class:`channel.measurement.RfMeasurement`; ``antennas``
    (N,) is 4 or 1 per node; ``active`` the indices of the nodes on the air, increasing.

    The reported (rx, tx) pairs are gathered once, in row-major order (each receiver's
    neighbours by increasing index), and each field serialised once for all receivers; a
    payload is then a join of memoryview slices of those buffers, so no per-neighbour or
    per-field numpy work remains in the per-node loop and the cost grows with the reported
    pairs.
    """
    act = np.asarray(active, dtype=np.intp)
    m = act.size
    if heard is None:
        reported = np.ones((m, m), bool)
    else:
        reported = np.asarray(heard, dtype=bool)
        reported = reported[act][:, act] if m < reported.shape[0] else reported.copy()
    np.fill_diagonal(reported, False)
    rows, cols = np.nonzero(reported)
    rx, tx = act[rows], act[cols]
    per_node = np.bincount(rows, minlength=m)
    first = np.concatenate([[0], np.cumsum(per_node)]).tolist()
    encoded = [encode_text(names[i], "node") for i in act]
    name_len = np.array([len(e) for e in encoded], dtype=np.int64)
    name_at = np.concatenate([[0], np.cumsum(name_len[cols])]).tolist()
    neighbour_names = memoryview(b"".join([encoded[c] for c in cols.tolist()]))
    head = RssReport.wire_layout.head  # version, tag and the fixed items up to the node name
    a_of = np.asarray(antennas)[act].astype(np.intp)
    own = np.arange(4)[None, :] < a_of[rows][:, None]  # a receiver's own antennas, per pair
    per_antenna = memoryview(np.asarray(rss_per_antenna)[rx, tx, :4][own].astype("<f4").tobytes())
    cell_at = np.concatenate([[0], np.cumsum(4 * a_of * per_node)]).tolist()
    pair = memoryview(np.asarray(pair_rss)[rx, tx].astype("<f4").tobytes())
    best = memoryview(np.asarray(best_antenna)[rx, tx].astype("u1").tobytes())
    conn = memoryview(np.asarray(connected)[rx, tx].astype("u1").tobytes())
    agg_k = np.asarray(aggregate_per_antenna, "<f4")[act]
    agg_blob, agg_stride = memoryview(agg_k.tobytes()), 4 * agg_k.shape[1]
    # argmax over each node's own antennas: slots beyond A masked with -inf (A = 0 -> 0)
    beyond = np.arange(agg_k.shape[1])[None, :] >= a_of[:, None]
    arg = np.where(beyond, np.float32(-np.inf), agg_k).argmax(axis=1).tolist()
    aggregate_row = np.asarray(aggregate, dtype=float)[act].tolist()
    out = []
    for p, a in enumerate(a_of.tolist()):
        lo, hi = first[p], first[p + 1]
        out.append(b"".join((
            head.pack(VERSION, Tag.RSS, t_us, a, aggregate_row[p], arg[p]),
            encoded[p], _COUNT.pack(hi - lo), neighbour_names[name_at[lo]:name_at[hi]],
            agg_blob[agg_stride * p:agg_stride * p + 4 * a],
            per_antenna[cell_at[p]:cell_at[p + 1]],
            pair[4 * lo:4 * hi], best[lo:hi], conn[lo:hi],
        )))
    return out
