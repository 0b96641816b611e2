"""The data mule's way home: fly to the base station, deliver the data over RF, land.

Once the upload is complete (:mod:`mission.datamule.datamule_mission`), the mule flies a
minimum-jerk path (2.30) (:meth:`mission.datamule.mule_flight.MuleFlight.fly_to`) to the
delivery point: ``standoff_m`` beside the base station, towards where the mule comes
from, ``height_m`` above it (the base's position from its fixed ``state/<base>``, a
surveyed ground station), so that it lands beside the base, not on it. While its radio
table (``net/rss/<mule>``) reports the base as a connected neighbour (C_ij of (3.22)) it
hands the data to its RF radio (:class:`mission.datamule.delivery.DeliverySender`); once
the base has acknowledged every chunk and the mule is at the point, it lands (the
vehicle's AUTO_LAND). Decisions 3-6 of docs/datamule.md, "Delivering to the base".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bridge.inbox import Inbox
from bridge.schemas.keys import state as state_key
from bridge.schemas.net import PayloadRx, PayloadTx, RssReport
from bridge.schemas.state import BodyState
from mission.datamule.delivery import DeliverySender
from mission.datamule.mule_flight import MuleFlight, Phase
from mission.kit.bodies import BodyView


@dataclass(frozen=True)
class HomecomingConfig:
    """Where and how the mule delivers.

    Attributes
    ----------
    base : str
        The base station's radio node (and body).
    standoff_m, height_m : float
        The delivery point beside the base (towards the mule) and above it, m.
    speed_m_s : float
        Mean speed of the minimum-jerk path home, m/s.
    chunk_bytes : int
        Size of each RF chunk, bytes.
    retry_s : float
        Unacknowledged chunks are handed again after this long without an ack, s.
    """

    base: str
    standoff_m: float = 0.5
    height_m: float = 1.0
    speed_m_s: float = 0.5
    chunk_bytes: int = 10_000
    retry_s: float = 2.0


class Homecoming:
    """The way home and the delivery (module docstring)."""

    def __init__(self, config: HomecomingConfig) -> None:
        self.config = config
        self.base_key = state_key(config.base)
        self.subscribes = {self.base_key: BodyState.decode}
        self.base_position: NDArray[np.float64] | None = None
        self.delivery: DeliverySender | None = None

    @property
    def delivered(self) -> bool:
        return self.delivery is not None and self.delivery.complete

    def delivery_point(self, position: NDArray[np.float64]) -> NDArray[np.float64]:
        """``standoff_m`` beside the base towards ``position``, ``height_m`` above it, m, ENU."""
        c, base = self.config, self.base_position
        away = position[:2] - base[:2]
        norm = float(np.hypot(*away))
        offset = away / norm * c.standoff_m if norm > 0 else np.zeros(2)
        return np.array([*(base[:2] + offset), base[2] + c.height_m])

    def in_range(self, report: RssReport | None) -> bool:
        """C_ij of (3.22) between the mule and the base, from the mule's radio table."""
        base = self.config.base
        if report is None or base not in report.neighbours:
            return False
        return bool(report.connected[report.neighbours.index(base)])

    def receive(self, rx: PayloadRx, t_us: int) -> None:
        """An RF payload for the mule: the base's acknowledgements."""
        if self.delivery is not None:
            self.delivery.receive(rx, t_us)

    def step(self, t_us: int, inbox: Inbox, flight: MuleFlight, me: BodyView, report: RssReport | None,
             bytes_on_board: int | None, first_message_id: int) -> list[PayloadTx]:
        """Leave for home once ``bytes_on_board`` is known (the upload complete); the chunks to
        hand the radio this step (ids from ``first_message_id``); land when delivered."""
        c = self.config
        base = inbox.latest(self.base_key)
        if base is not None:
            self.base_position = np.asarray(base.position, float)
        if flight.phase == Phase.SEARCH and bytes_on_board is not None and self.base_position is not None:
            flight.fly_to(self.delivery_point(me.position), c.speed_m_s, t_us)
            self.delivery = DeliverySender(c.base, bytes_on_board, c.chunk_bytes, c.retry_s)
        if self.delivery is None:
            return []
        out = self.delivery.send(t_us, self.in_range(report), first_message_id)
        if self.delivery.complete and flight.phase == Phase.DELIVER:
            flight.land()
        return out

    def summary(self, flight: MuleFlight) -> dict:
        """The flight home and the RF delivery; instants in sim time, s."""
        d = self.delivery

        def sim(t_us: int | None) -> float | None:
            return None if t_us is None else t_us / 1e6

        return {
            "base": self.config.base,
            "target_m": None if flight.path is None else [round(float(v), 6) for v in flight.path.target],
            "return_started_s": sim(flight.return_since_us),
            "arrived_s": sim(flight.arrived_us),
            "first_chunk_sent_s": None if d is None else sim(d.first_sent_us),
            "bytes_to_deliver": None if d is None else d.total,
            "bytes_acknowledged": 0 if d is None else d.bytes_acked,
            "chunks": None if d is None else d.count,
            "chunks_handed_to_radio": 0 if d is None else d.handed,
            "t_delivered_s": None if d is None else sim(d.delivered_us),
            "complete": self.delivered,
            "landed": flight.landed,
        }
