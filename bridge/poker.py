"""Wake a thread blocked on a zenoh FIFO so that it can look at the clock.

The coordinator and every participant read the lockstep messages from zenoh's FIFO in
their main thread (1.3-1.45x faster than callbacks feeding a queue, docs/bus.md) and read
the clock only when a :class:`Poker` wakes them: an empty session-local sample on the
FIFO's key every :data:`POKE_S`, and once more at a deadline when one is set. So timeouts,
health checks and signals still run, and no step pays for a clock read.
"""

from __future__ import annotations

import threading
import time

import zenoh

POKE_S = 0.2


class Poker:
    """Puts an empty session-local sample on ``key`` every :data:`POKE_S` from its own thread.

    Parameters
    ----------
    session : zenoh.Session
        The session whose subscriber on ``key`` is to be woken.
    key : str
        A key the woken FIFO subscribes to; the empty payload tells the reader it is a poke.
    name : str
        Name of the poking thread.
    """

    def __init__(self, session: zenoh.Session, key: str, name: str) -> None:
        self._session = session
        self._key = key
        self._deadline: float | None = None
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def poke(self) -> None:
        """Wake the reader now (from any thread)."""
        self._session.put(self._key, b"", allowed_destination=zenoh.Locality.SESSION_LOCAL)

    def poke_at(self, deadline: float | None) -> None:
        """Also wake the reader at ``deadline`` (``time.monotonic()``), so that a timeout
        fires on time rather than up to :data:`POKE_S` after it; None: no deadline."""
        self._deadline = deadline

    def stop(self) -> None:
        self._stopped.set()
        self._thread.join(1.0)

    def _run(self) -> None:
        while True:
            due = self._deadline
            wait_s = POKE_S if due is None else min(POKE_S, max(0.0, due - time.monotonic()))
            if self._stopped.wait(wait_s):
                return
            if due is not None and self._deadline == due and time.monotonic() >= due:
                self._deadline = None  # the deadline's poke is this one
            try:
                self.poke()
            except zenoh.ZError:  # the session is closing
                return
