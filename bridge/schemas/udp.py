"""Ground-tool datagrams to a vehicle and the vehicle's verdict on their senders, version 1.

``mav/<sysid>/in/udp`` (:class:`UdpDatagram`): one datagram a ground tool sent to a UDP
link of vehicle ``sysid`` (bridge.mavlink_udp), with the address it came from.
``mav/<sysid>/udp/peers`` (:class:`UdpPeers`): the senders whose datagrams of one step
held a frame the vehicle accepted as authentic (good CRC, a known message, a valid
signature where signing is required: vehicles.mav.endpoint). The UDP link admits a new
peer only from this verdict, so the link never parses or checks MAVLink itself.

Binary layouts (little endian; addresses IPv4, as the links bind)::

    UdpDatagram: u8 version  u8 link (0 GCS, 1 API)  4s address  u16 port  datagram bytes
    UdpPeers:    u8 version  u16 n  n x (u8 link  4s address  u16 port)
"""

from __future__ import annotations

import socket
import struct
from dataclasses import dataclass

from bridge.schemas.clock import SchemaError

VERSION = 1
_VERSION = struct.Struct("<B")
_PEER = struct.Struct("<B4sH")
_COUNT = struct.Struct("<H")


@dataclass(frozen=True)
class UdpPeer:
    """A ground tool's address on one link of a vehicle.

    Attributes
    ----------
    link : int
        The vehicle's link: 0 GCS, 1 API (bridge.mavlink_udp).
    host : str
        IPv4 address the datagram came from.
    port : int
        UDP port it came from.
    """

    link: int
    host: str
    port: int

    @property
    def address(self) -> tuple[str, int]:
        return self.host, self.port

    def pack(self) -> bytes:
        try:
            return _PEER.pack(self.link, socket.inet_aton(self.host), self.port)
        except (OSError, struct.error) as exc:
            raise SchemaError(f"cannot encode UDP peer {self}: {exc}") from exc

    @classmethod
    def unpack_from(cls, data: bytes, offset: int) -> UdpPeer:
        link, host, port = _PEER.unpack_from(data, offset)
        return cls(link, socket.inet_ntoa(host), port)


def _check_version(data: bytes, what: str) -> None:
    if not data:
        raise SchemaError(f"empty {what} message")
    if data[0] != VERSION:
        raise SchemaError(f"{what} has schema version {data[0]}, expected {VERSION}")


@dataclass(frozen=True)
class UdpDatagram:
    """One datagram from a ground tool, as the link received it.

    Attributes
    ----------
    peer : UdpPeer
        Where it came from.
    data : bytes
        The datagram, unchanged (zero or more MAVLink frames, or anything at all).
    """

    peer: UdpPeer
    data: bytes

    def encode(self) -> bytes:
        return _VERSION.pack(VERSION) + self.peer.pack() + bytes(self.data)

    @classmethod
    def decode(cls, data: bytes) -> UdpDatagram:
        _check_version(data, "UDP datagram")
        head = _VERSION.size + _PEER.size
        if len(data) < head:
            raise SchemaError(f"UDP datagram message of {len(data)} bytes, expected at least {head}")
        return cls(UdpPeer.unpack_from(data, _VERSION.size), bytes(data[head:]))


@dataclass(frozen=True)
class UdpPeers:
    """The senders a vehicle heard an authentic frame from during one step.

    Attributes
    ----------
    peers : tuple of UdpPeer
        In the order their first authentic datagram arrived, each once.
    """

    peers: tuple[UdpPeer, ...]

    def encode(self) -> bytes:
        return (_VERSION.pack(VERSION) + _COUNT.pack(len(self.peers))
                + b"".join(peer.pack() for peer in self.peers))

    @classmethod
    def decode(cls, data: bytes) -> UdpPeers:
        _check_version(data, "UDP peers")
        head = _VERSION.size + _COUNT.size
        count = _COUNT.unpack_from(data, _VERSION.size)[0] if len(data) >= head else -1
        if len(data) != head + count * _PEER.size:
            raise SchemaError(f"UDP peers message of {len(data)} bytes does not hold its peers")
        return cls(tuple(UdpPeer.unpack_from(data, head + i * _PEER.size) for i in range(count)))
