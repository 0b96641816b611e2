"""MAVLink over UDP for ground tools, the way PX4 SITL offers it.

For vehicle instance ``i`` (its position in ``vehicles``), like PX4 SITL:

* GCS link: bound to ``bind:gcs_local_port + i``, sending to ``remote_host:gcs_remote_port``
  (QGroundControl listens on 14550);
* API link: bound to ``bind:api_local_port + i``, sending to
  ``remote_host:api_remote_port + i`` (MAVSDK, MAVROS and other offboard APIs use 14540+i).

Frames the vehicle published during step k (``mav/<sysid>/out``) are sent at step k+1;
datagrams received by then are published with their sender on ``mav/<sysid>/in/udp``
(bridge.schemas.udp), so the vehicle sees them at step k+2 and checks them (CRC, and the
signature when it requires one). Each link also answers other ground tools, but only
those the vehicle vouched for: the senders of authentic frames come back on
``mav/<sysid>/udp/peers`` and enter the link's :class:`~bridge.udp_peers.PeerTable`
(admission and eviction rules there). Every datagram is relayed to the vehicle whoever
sent it; the vehicle decides what to obey. UDP input is the one nondeterministic thing in
a run: it is whatever the tools send.

Parameters (:class:`Params`): ``vehicles`` (system ids), ``bind`` ("127.0.0.1"), ``remote_host``
("127.0.0.1"), ``gcs_local_port`` (18570), ``gcs_remote_port`` (14550), ``api_local_port``
(14580), ``api_remote_port`` (14540), ``max_peers`` (8), ``peer_timeout_s`` (10).
"""

from __future__ import annotations

import errno
import logging
import socket
from collections.abc import Sequence
from dataclasses import dataclass

from bridge.inbox import Received
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.keys import mav_in_udp, mav_out, mav_udp_peers
from bridge.schemas.udp import UdpDatagram, UdpPeer, UdpPeers
from bridge.udp_peers import Address, PeerTable

log = logging.getLogger(__name__)

MAX_DATAGRAMS_PER_STEP = 2000  # per link; bounds a step's work under a flood


@dataclass
class UdpLink:
    """One bound UDP socket of one vehicle, with the peers it answers."""

    name: str
    sock: socket.socket
    peers: PeerTable
    datagrams_in: int = 0
    bytes_in: int = 0
    datagrams_out: int = 0
    send_errors: int = 0

    def send(self, data: bytes) -> None:
        for peer in self.peers.destinations:
            try:
                self.sock.sendto(data, peer)
                self.datagrams_out += 1
            except OSError as exc:  # nobody listening, buffer full: UDP may drop
                self.send_errors += 1
                if exc.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.ENOBUFS):
                    log.debug("%s: sendto %s failed: %s", self.name, peer, exc)

    def receive(self) -> list[tuple[Address, bytes]]:
        """The datagrams waiting (at most MAX_DATAGRAMS_PER_STEP), each with its sender."""
        datagrams = []
        for _ in range(MAX_DATAGRAMS_PER_STEP):
            try:
                data, peer = self.sock.recvfrom(65535)
            except BlockingIOError:
                break
            except OSError as exc:  # e.g. ICMP port unreachable reported on a later call
                log.debug("%s: recvfrom failed: %s", self.name, exc)
                continue
            self.datagrams_in += 1
            self.bytes_in += len(data)
            datagrams.append((peer, data))
        return datagrams


# The endpoint drains its sockets once per bus step; a ground tool's burst (a parameter or
# plan upload, a fuzzer) while this process waits for the CPU must not overflow the kernel's
# default ~208 KiB (~270 small datagrams). Linux caps the request at net.core.rmem_max.
RECEIVE_BUFFER_BYTES = 4 * 1024 * 1024


def _bind(host: str, port: int) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise OSError(f"cannot bind MAVLink UDP port {host}:{port}: {exc.strerror}") from exc
    sock.setblocking(False)
    return sock


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the UDP endpoint (see the module docstring)."""

    vehicles: tuple[int, ...] = param((1,), ref="system_id", doc="MAVLink system ids to serve, instance order")
    bind: str = param("127.0.0.1", doc="local address of every link")
    remote_host: str = param("127.0.0.1", doc="where the GCS and API links send")
    gcs_local_port: int = param(18570, ge=1, le=65535, doc="GCS link of instance i binds this + i")
    gcs_remote_port: int = param(14550, ge=1, le=65535, doc="QGroundControl's port")
    api_local_port: int = param(14580, ge=1, le=65535, doc="API link of instance i binds this + i")
    api_remote_port: int = param(14540, ge=1, le=65535, doc="MAVSDK/MAVROS port of instance 0 (+ i)")
    max_peers: int = param(8, ge=0, doc="peers a link answers besides its default one")
    peer_timeout_s: float = param(10.0, unit="s", gt=0.0, le=86400.0,
                                  doc="a full link replaces a peer silent this long (sim time)")


class MavlinkUdp:
    """The UDP endpoint participant (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = context.params
        self.context = context
        self.system_ids = list(p.vehicles)
        self.links: dict[int, list[UdpLink]] = {}
        timeout_us = round(p.peer_timeout_s * 1e6)
        try:
            for i, sysid in enumerate(self.system_ids):
                self.links[sysid] = []  # index = UdpPeer.link: 0 GCS, 1 API
                for kind, local, remote in (("gcs", p.gcs_local_port + i, p.gcs_remote_port),
                                            ("api", p.api_local_port + i, p.api_remote_port + i)):
                    name = f"sys{sysid}/{kind}"
                    table = PeerTable(name, (p.remote_host, remote), p.max_peers, timeout_us)
                    self.links[sysid].append(UdpLink(name, _bind(p.bind, local), table))
        except OSError:
            self.close()
            raise
        self.publishes = [mav_in_udp(s) for s in self.system_ids]
        self.subscribes = {key: decoder for s in self.system_ids
                           for key, decoder in ((mav_out(s), None), (mav_udp_peers(s), UdpPeers.decode))}
        self._out_keys = {mav_out(s): s for s in self.system_ids}
        self._peer_keys = {mav_udp_peers(s): s for s in self.system_ids}

    def step(self, info: StepInfo, inbox: Sequence[Received]) -> None:
        for message in inbox:
            sysid = self._out_keys.get(message.key)
            if sysid is not None:
                for link in self.links[sysid]:
                    link.send(message.payload)
            sysid = self._peer_keys.get(message.key)
            if sysid is not None:
                self._admit(self.links[sysid], message.value, info.t_us)
        for sysid, links in self.links.items():
            for index, link in enumerate(links):
                for (host, port), data in link.receive():
                    self.context.publish(mav_in_udp(sysid), UdpDatagram(UdpPeer(index, host, port), data).encode())

    @staticmethod
    def _admit(links: list[UdpLink], verdict: UdpPeers, t_us: int) -> None:
        """Admit or refresh the senders the vehicle vouched for."""
        for peer in verdict.peers:
            if 0 <= peer.link < len(links):
                links[peer.link].peers.heard(peer.address, t_us)

    def finish(self, info: StepInfo, inbox: Sequence[Received]) -> dict:
        return {
            link.name: {
                "local": "%s:%d" % link.sock.getsockname(),
                "datagrams_in": link.datagrams_in,
                "bytes_in": link.bytes_in,
                "datagrams_out": link.datagrams_out,
                "send_errors": link.send_errors,
                "peers": ["%s:%d" % peer for peer in link.peers.last_heard_us],
                "peers_admitted": link.peers.admitted,
                "peers_evicted": link.peers.evicted,
                "peers_refused": link.peers.refused,
            }
            for links in self.links.values()
            for link in links
        }

    def close(self) -> None:
        for links in self.links.values():
            for link in links:
                link.sock.close()


def create(context: ParticipantContext) -> MavlinkUdp:
    return MavlinkUdp(context)
