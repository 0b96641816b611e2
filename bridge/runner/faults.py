"""Test-only fault injection for participant processes: the explicit test seam.

A real run has no faults (``RunnerConfig.faults`` and ``LaunchOptions.faults`` are None).
Tests hand a :class:`Faults` to :func:`bridge.launcher.launch`; the runner reads it once at
start-up and, only when it names this participant, wraps the clock FIFO's ``recv``, so the
step loops never look at it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import zenoh

from bridge.schemas.clock import decode_done


@dataclass(frozen=True)
class Deafness:
    """``listener`` stops hearing ``peer``'s dones from step ``from_step`` on, as if the
    link between the two had failed while both still reach the coordinator."""

    listener: str
    peer: str
    from_step: int


@dataclass(frozen=True)
class Faults:
    """Faults to inject into a run (tests only, never in a scenario).

    Attributes
    ----------
    deaf : tuple of Deafness
        Peer dones to drop under the one-hop barrier (tests/test_bus_one_hop.py watches the
        run fall back to ticks).
    """

    deaf: tuple[Deafness, ...] = ()

    def to_json(self) -> dict:
        return {"deaf": [[d.listener, d.peer, d.from_step] for d in self.deaf]}

    @classmethod
    def from_json(cls, data: dict) -> Faults:
        return cls(tuple(Deafness(str(a), str(b), int(k)) for a, b, k in data.get("deaf", ())))

    def deafen(self, receive: Callable[[], zenoh.Sample], me: str,
               peer_key: Callable[[str], str]) -> Callable[[], zenoh.Sample]:
        """``receive`` (a FIFO's ``recv``) without the peer dones ``me`` is deaf to.

        ``peer_key`` gives the key a peer's dones arrive on. Returns ``receive`` itself
        when ``me`` hears everyone.
        """
        deaf_from = {peer_key(d.peer): d.from_step for d in self.deaf if d.listener == me}
        if not deaf_from:
            return receive

        def receive_heard() -> zenoh.Sample:
            while True:
                sample = receive()
                from_step = deaf_from.get(str(sample.key_expr))
                if from_step is None or decode_done(sample.payload.to_bytes())[0] < from_step:
                    return sample

        return receive_heard
