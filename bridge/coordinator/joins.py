"""Who takes part: join requests answered, liveliness tokens watched."""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING

import zenoh

from bridge.connection import direct
from bridge.coordinator.result import CoordinatorError
from bridge.poker import POKE_S, Poker
from bridge.schemas.clock import JoinReply, JoinRequest, SchemaError
from bridge.schemas.keys import RunKeys

if TYPE_CHECKING:  # annotations only: the launcher builds it (bridge.security.run)
    from bridge.security.declared import DoneKeys


class Joins:
    """Answers the participants' join queries and notes whose liveliness token vanished.

    Runs on zenoh's threads (short callbacks that never block). A name not in the run, or
    one that already joined from another process, is refused. With ``done_keys`` (a secure
    run) participant ``name`` must ask on ``clock/join/<name>``, the one join key zenoh's
    access control lets the holder of ``name``'s certificate query
    (:mod:`bridge.security.acl`), and declare no key the scenario does not give it.

    Attributes
    ----------
    left : set of str
        Participants whose token disappeared (the reader is poked when one does).
    """

    def __init__(self, session: zenoh.Session, keys: RunKeys, expected: list[str], poker: Poker,
                 done_keys: DoneKeys | None = None) -> None:
        self.expected = expected
        self.bound = done_keys is not None
        self._done_keys = done_keys
        self.left: set[str] = set()
        self._keys = keys
        self._poker = poker
        self._joined: dict[str, JoinRequest] = {}
        self._lock = threading.Lock()
        self._all_joined = threading.Event()
        self._alive_sub = session.liveliness().declare_subscriber(keys.alive.any, direct(self._on_alive))
        # clock/join/** also matches clock/join itself (the key of a plain run's joins)
        self._queryable = session.declare_queryable(f"{keys.join}/**", direct(self._on_join))

    def wait(self, started: float, timeout_s: float, health_check, stop: threading.Event) -> None:
        """Return once everyone joined; raise :class:`CoordinatorError` when a local process
        died, the user stopped, or someone is missing ``timeout_s`` after ``started``."""
        while not self._all_joined.wait(POKE_S):
            problem = health_check(False)
            if problem:
                raise CoordinatorError(f"{problem} before the run started", 0)
            if stop.is_set():
                raise CoordinatorError("stopped before every participant joined", 0)
            if time.monotonic() - started > timeout_s:
                with self._lock:
                    missing = [n for n in self.expected if n not in self._joined]
                raise CoordinatorError(
                    f"participant(s) {', '.join(missing)} did not join within {timeout_s:g} s", 0
                )

    def _on_alive(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:
            self.left.add(str(sample.key_expr).rsplit("/", 1)[-1])
            self._poker.poke()

    def _on_join(self, query: zenoh.Query) -> None:
        asked_on = str(query.key_expr)
        if asked_on != self._keys.join and not asked_on.startswith(f"{self._keys.join}/"):
            return  # a wildcard query: no answer
        try:
            request = JoinRequest.decode(query.payload.to_bytes() if query.payload else b"")
        except SchemaError as exc:
            query.reply(asked_on, JoinReply(False, str(exc)).encode())
            return
        with self._lock:
            known = self._joined.get(request.name)
            if self.bound and asked_on != f"{self._keys.join}/{request.name}":
                reply = JoinReply(False, f"{request.name!r} must join on its own key, not {asked_on}")
            elif request.name not in self.expected:
                reply = JoinReply(False, f"{request.name!r} is not a participant of this run")
            elif self._done_keys is not None and self._done_keys.unexpected(request.name, request.publishes):
                extra = ", ".join(self._done_keys.unexpected(request.name, request.publishes))
                reply = JoinReply(False, f"{request.name!r} declares publishing on {extra}, which this run's "
                                  "scenario does not give it (other code or parameters on its host?)")
            elif known is not None and (known.pid, known.host) != (request.pid, request.host):
                reply = JoinReply(False, f"{request.name!r} has already joined from another process")
            else:
                self._joined[request.name] = request
                reply = JoinReply(True)
                if len(self._joined) == len(self.expected):
                    self._all_joined.set()
        query.reply(asked_on, reply.encode())
