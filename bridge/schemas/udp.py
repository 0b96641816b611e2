"""Ground-tool datagrams to a vehicle and the vehicle's verdict on their senders, version 1.

``mav/<sysid>/in/udp`` (:class:`UdpDatagram`): one datagram a ground tool sent to a UDP
link of vehicle ``sysid`` (bridge.mavlink_udp), with the address it came from.
``mav/<sysid>/udp/peers`` (:class:`UdpPeers`): the senders whose datagrams of one step
held a frame the vehicle accepted as authentic (good CRC, a known message, a valid
signature where signing is required: vehicles.mav.endpoint). The UDP link admits a new
peer only from this verdict, so the link never parses or checks MAVLink itself.

Both are declared through :mod:`bridge.schemas.codec` (addresses IPv4, as the links bind)::

    UdpDatagram: u8 version  u8 link (0 GCS, 1 API)  4s address  u16 port  datagram bytes
    UdpPeers:    u8 version  u16 n  n x (u8 link  4s address  u16 port)
"""

from __future__ import annotations

from dataclasses import dataclass

from bridge.schemas.codec import U8, U16, IPv4, Nested, Records, Rest, payload, wire

VERSION = 1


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

    link: int = wire(U8)
    host: str = wire(IPv4)
    port: int = wire(U16)

    @property
    def address(self) -> tuple[str, int]:
        return self.host, self.port

    def pack(self) -> bytes:
        """The peer's 7 bytes (link, address, port); SchemaError if it has no IPv4 form."""
        return _PEER.pack(self)


_PEER = Nested(UdpPeer)


@payload(VERSION, what="UDP datagram")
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

    peer: UdpPeer = wire(Nested(UdpPeer))
    data: bytes = wire(Rest())


@payload(VERSION, what="UDP peers")
@dataclass(frozen=True)
class UdpPeers:
    """The senders a vehicle heard an authentic frame from during one step.

    Attributes
    ----------
    peers : tuple of UdpPeer
        In the order their first authentic datagram arrived, each once.
    """

    peers: tuple[UdpPeer, ...] = wire(Records(UdpPeer))
