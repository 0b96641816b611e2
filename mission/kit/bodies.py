"""What a mission observes: bodies from ``mocap/<name>``, radios from ``net/rss/<node>``.

As in the dissertation's lab (Sec. 2.6.2) a mission sees poses only: :class:`BodyTracker`
keeps the newest :class:`~bridge.schemas.mocap.MocapSample` of each body it follows and
differentiates its positions into a velocity with
:class:`mission.kit.differentiator.MocapDifferentiator` (6-tap FIR). :class:`RssTracker` keeps
the newest :class:`~bridge.schemas.net.RssReport` of its own radio (the channel service
publishes one per node and step).

Usage in a participant::

    self.bodies = BodyTracker(("sensors-0", "sensors-1", "relay"))
    self.subscribes = {**self.bodies.subscribes, ...}
    def step(self, info, inbox):
        self.bodies.update(inbox)
        p, v = self.bodies.position("relay"), self.bodies.velocity("relay")
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bridge.geometry import heading_from_quaternion
from bridge.inbox import Inbox
from bridge.schemas.keys import mocap as mocap_key
from bridge.schemas.keys import rss_key
from bridge.schemas.mocap import MocapSample
from bridge.schemas.net import RssReport
from mission.kit.differentiator import MocapDifferentiator


@dataclass(frozen=True)
class BodyView:
    """What the mission knows of one body at a step (ENU, SI units).

    Attributes
    ----------
    t_us : int
        When the newest pose was true, us.
    position, velocity : ndarray
        m and m/s, shape (3,); velocity from differentiated, FIR-filtered mocap.
    attitude_q : ndarray
        (w, x, y, z), shape (4,).
    """

    t_us: int
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    attitude_q: NDArray[np.float64]

    @property
    def heading(self) -> float:
        """Heading of the body x axis, rad, ENU (0 = east, counter-clockwise)."""
        return heading_from_quaternion(self.attitude_q)


class BodyTracker:
    """Newest mocap pose and filtered velocity of each body followed (module docstring).

    Parameters
    ----------
    names : iterable of str
        Bodies to follow.
    velocities : iterable of str, optional
        The bodies whose velocity is needed (default: all); the others report zeros.
    fir_taps : int
        FIR length of the differentiator (6: fifth order, Sec. 2.6.2).
    """

    def __init__(self, names: Iterable[str], velocities: Iterable[str] | None = None, fir_taps: int = 6) -> None:
        self.names = tuple(names)
        self.keys = {name: mocap_key(name) for name in self.names}
        wanted = self.names if velocities is None else tuple(velocities)
        self._motion = {name: MocapDifferentiator(fir_taps) for name in self.names if name in wanted}
        self._views: dict[str, BodyView] = {}
        self._zero = np.zeros(3)

    @property
    def subscribes(self) -> dict:
        return {key: MocapSample.decode for key in self.keys.values()}

    def update(self, inbox: Inbox) -> None:
        """Take this step's mocap samples (every one, in order, so the FIR sees each)."""
        for name, key in self.keys.items():
            motion = self._motion.get(name)
            for sample in inbox.values(key):
                velocity = self._zero if motion is None else motion.update(sample.t_us, sample.position)[0].copy()
                self._views[name] = BodyView(sample.t_us, np.asarray(sample.position, float),
                                             velocity, np.asarray(sample.attitude_q, float))

    def ready(self) -> bool:
        """Whether every body has been seen at least once."""
        return len(self._views) == len(self.names)

    def get(self, name: str) -> BodyView | None:
        return self._views.get(name)

    def position(self, name: str) -> NDArray[np.float64]:
        return self._views[name].position

    def velocity(self, name: str) -> NDArray[np.float64]:
        return self._views[name].velocity


class RssTracker:
    """Newest RSS table of one radio (``net/rss/<node>``, (3.16)-(3.21), (3.28))."""

    def __init__(self, node: str) -> None:
        self.node, self.key = node, rss_key(node)
        self.report: RssReport | None = None

    @property
    def subscribes(self) -> dict:
        return {self.key: RssReport.decode}

    def update(self, inbox: Inbox) -> RssReport | None:
        self.report = inbox.latest(self.key, self.report)
        return self.report

    def rss_from(self, neighbour: str) -> float:
        """RSS_{node, neighbour} after diversity, dBW (-inf before a report or unheard)."""
        return float("-inf") if self.report is None else self.report.rss_from(neighbour)

    def aggregate(self) -> tuple[float, int]:
        """(3.28): the aggregate RSS after diversity, dBW, and its 0-based antenna."""
        if self.report is None:
            return float("-inf"), 0
        return float(self.report.aggregate), int(self.report.aggregate_antenna)
