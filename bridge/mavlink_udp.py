"""MAVLink over UDP for ground tools, the way PX4 SITL offers it.

For vehicle instance ``i`` (its position in ``vehicles``), like PX4 SITL:

* GCS link: bound to ``bind:gcs_local_port + i``, sending to ``remote_host:gcs_remote_port``
  (QGroundControl listens on 14550);
* API link: bound to ``bind:api_local_port + i``, sending to
  ``remote_host:api_remote_port + i`` (MAVSDK, MAVROS and other offboard APIs use 14540+i).

Each link also answers whoever sends to it. Frames the vehicle published during step k
(``mav/<sysid>/out``) are sent at step k+1; datagrams received by then are published on
``mav/<sysid>/in/udp``, so the vehicle sees them at step k+2 and checks their signature
when it requires one. UDP input is the one nondeterministic thing in a run: it is whatever
the tools send.

Parameters (:class:`Params`): ``vehicles`` (system ids), ``bind`` ("127.0.0.1"), ``remote_host``
("127.0.0.1"), ``gcs_local_port`` (18570), ``gcs_remote_port`` (14550), ``api_local_port``
(14580), ``api_remote_port`` (14540), ``max_peers`` (8).
"""

from __future__ import annotations

import errno
import logging
import socket
from collections.abc import Sequence
from dataclasses import dataclass, field

from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import Message
from bridge.schemas.keys import mav_in_udp, mav_out

log = logging.getLogger(__name__)

MAX_DATAGRAMS_PER_STEP = 2000  # per link; bounds a step's work under a flood


@dataclass
class UdpLink:
    """One bound UDP socket of one vehicle, with the peers it answers."""

    name: str
    sock: socket.socket
    default_peer: tuple[str, int]
    max_peers: int
    peers: list[tuple[str, int]] = field(default_factory=list)
    datagrams_in: int = 0
    bytes_in: int = 0
    datagrams_out: int = 0
    send_errors: int = 0

    def send(self, data: bytes) -> None:
        for peer in [self.default_peer, *self.peers]:
            try:
                self.sock.sendto(data, peer)
                self.datagrams_out += 1
            except OSError as exc:  # nobody listening, buffer full: UDP may drop
                self.send_errors += 1
                if exc.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.ENOBUFS):
                    log.debug("%s: sendto %s failed: %s", self.name, peer, exc)

    def receive(self) -> list[bytes]:
        datagrams = []
        for _ in range(MAX_DATAGRAMS_PER_STEP):
            try:
                data, peer = self.sock.recvfrom(65535)
            except BlockingIOError:
                break
            except OSError as exc:  # e.g. ICMP port unreachable reported on a later call
                log.debug("%s: recvfrom failed: %s", self.name, exc)
                continue
            if peer != self.default_peer and peer not in self.peers:
                if len(self.peers) >= self.max_peers:
                    self.peers.pop(0)
                self.peers.append(peer)
            self.datagrams_in += 1
            self.bytes_in += len(data)
            datagrams.append(data)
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


class MavlinkUdp:
    """The UDP endpoint participant (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = context.params
        self.context = context
        self.system_ids = list(p.vehicles)
        self.links: dict[int, list[UdpLink]] = {}
        try:
            for i, sysid in enumerate(self.system_ids):
                self.links[sysid] = [
                    UdpLink(f"sys{sysid}/gcs", _bind(p.bind, p.gcs_local_port + i),
                            (p.remote_host, p.gcs_remote_port), p.max_peers),
                    UdpLink(f"sys{sysid}/api", _bind(p.bind, p.api_local_port + i),
                            (p.remote_host, p.api_remote_port + i), p.max_peers),
                ]
        except OSError:
            self.close()
            raise
        self.publishes = [mav_in_udp(s) for s in self.system_ids]
        self.subscribes = [mav_out(s) for s in self.system_ids]
        self._out_keys = {mav_out(s): s for s in self.system_ids}

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        for message in inbox:
            sysid = self._out_keys.get(message.key)
            if sysid is not None:
                for link in self.links[sysid]:
                    link.send(message.payload)
        for sysid, links in self.links.items():
            for link in links:
                for datagram in link.receive():
                    self.context.publish(mav_in_udp(sysid), datagram)

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        return {
            link.name: {
                "local": "%s:%d" % link.sock.getsockname(),
                "datagrams_in": link.datagrams_in,
                "bytes_in": link.bytes_in,
                "datagrams_out": link.datagrams_out,
                "send_errors": link.send_errors,
                "peers": ["%s:%d" % peer for peer in link.peers],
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
