"""Whom a vehicle's UDP link answers: its configured ground station and the peers it admitted.

The link learns a sender's authenticity only from the vehicle (``mav/<sysid>/udp/peers``,
bridge.schemas.udp): a peer is admitted after the vehicle accepted a frame from it (good
CRC, a known message, validly signed where signing is required). Datagrams that prove
nothing (garbage, unsigned frames to a signing vehicle) never enter the table, whatever
their number or source ports.

The rule when the table is full follows PX4 SITL, which keeps the partner a UDP link
first heard and never lets a newcomer displace it: a new peer is refused while every
admitted peer is live. Unlike PX4 a table has room for several peers, and a peer silent
for longer than the timeout (simulated time; PX4's data-link-loss time COM_DL_LOSS_T is
10 s) gives its place to the newcomer, the least recently heard one first, so a tool
restarted on a new port gets back in. The configured peer is not in the table: it is
always answered and never evicted.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

log = logging.getLogger(__name__)

Address = tuple[str, int]


@dataclass
class PeerTable:
    """The peers of one link, with when the vehicle last vouched for each.

    Parameters
    ----------
    name : str
        The link's name, for log lines ("sys1/gcs").
    default_peer : Address
        The configured ground station: always answered, never in the table.
    capacity : int
        Admitted peers at most, besides ``default_peer``.
    timeout_us : int
        A peer silent longer than this (simulated time, µs) may be replaced.
    """

    name: str
    default_peer: Address
    capacity: int
    timeout_us: int
    last_heard_us: dict[Address, int] = field(default_factory=dict)
    admitted: int = 0
    evicted: int = 0
    refused: int = 0

    @property
    def destinations(self) -> list[Address]:
        """Where the link sends: the configured peer, then the admitted ones in admission order."""
        return [self.default_peer, *self.last_heard_us]

    def heard(self, peer: Address, t_us: int) -> bool:
        """The vehicle accepted a frame from ``peer`` at ``t_us``: refresh or admit it.

        Returns whether ``peer`` is answered from now on (False: the table is full of
        live peers, the newcomer is refused).
        """
        if peer == self.default_peer:
            return True
        if peer in self.last_heard_us:
            self.last_heard_us[peer] = t_us
            return True
        if len(self.last_heard_us) >= self.capacity:
            stalest = min(self.last_heard_us, key=self.last_heard_us.__getitem__, default=None)
            if stalest is None or t_us - self.last_heard_us[stalest] <= self.timeout_us:
                if self.refused == 0:
                    log.warning("%s: peer table full (%d live peers), refusing %s:%d and later newcomers",
                                self.name, self.capacity, *peer)
                self.refused += 1
                return False
            silent_s = (t_us - self.last_heard_us.pop(stalest)) * 1e-6
            self.evicted += 1
            log.info("%s: peer %s:%d silent for %.1f s, replaced by %s:%d", self.name, *stalest,
                     silent_s, *peer)
        self.last_heard_us[peer] = t_us
        self.admitted += 1
        log.info("%s: new peer %s:%d", self.name, *peer)
        return True
