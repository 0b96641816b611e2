"""A participant's end of the clock: its zenoh entities, joining the run, and giving up when
the clock goes quiet (the coordinator is gone) or after a stop signal."""

from __future__ import annotations

import os
import signal
import socket
import sys
import time

import zenoh

from bridge.barrier import BarrierMode
from bridge.exit_codes import EXIT_FAILED
from bridge.poker import Poker
from bridge.runner.config import RunAborted, RunnerConfig
from bridge.schemas.clock import JoinReply, JoinRequest
from bridge.schemas.keys import RunKeys


TERM_GRACE_S = 1.0  # how long a participant told to stop keeps answering the clock


class TermRequest:
    """SIGTERM or SIGHUP to a participant process (its handler).

    With its launcher alive the signal is most often one sent to every process of the run
    (systemd's control-group stop, Slurm's scancel): the launcher got it too and stops the
    run at a step boundary, so the participant goes on answering the clock to take part in
    that stop. It leaves (:meth:`Silence.check`) when the clock goes quiet after the signal
    (the launcher's own SIGTERM, once a run failed) or :data:`TERM_GRACE_S` after it (this
    process alone was told to stop). With the launcher gone (``PR_SET_PDEATHSIG``) it
    leaves at once.
    """

    def __init__(self) -> None:
        self.parent = os.getppid()
        self.at: float | None = None
        self.signal_name = ""

    def __call__(self, signum: int, frame: object = None) -> None:
        if os.getppid() != self.parent:  # the launcher is gone: nobody will stop this run
            sys.exit(EXIT_FAILED)
        if self.at is None:
            self.at, self.signal_name = time.monotonic(), signal.Signals(signum).name


class ClockLink:
    """The zenoh entities a participant steps with, declared before it joins.

    Attributes
    ----------
    clock : zenoh.Subscriber
        FIFO of ticks and, under the one-hop barrier, the peers' dones; read in the main
        thread, woken by :attr:`poker` (:mod:`bridge.poker`).
    to_coordinator : zenoh.Publisher
        Where this participant's dones go to the coordinator.
    to_peers : zenoh.Publisher or None
        Where its dones go to the other participants (one-hop barrier only).

    Parameters
    ----------
    clock_handler : zenoh handler, optional
        The handler of :attr:`clock` (default zenoh's FIFO, which holds back zenoh's
        receiving thread when full). A participant whose ticks may wait unread for long,
        the Python API's while its caller does not step, takes a ring: the coordinator's
        re-sends of a held tick overwrite each other instead of stalling the session.
    """

    def __init__(self, session: zenoh.Session, keys: RunKeys, config: RunnerConfig,
                 term: TermRequest | None = None, clock_handler: object | None = None) -> None:
        self.term = term or TermRequest()
        one_hop = config.barrier is BarrierMode.ONE_HOP
        self._token = session.liveliness().declare_token(keys.alive(config.name))
        clock_key = keys.tick_and_peers if one_hop else keys.tick
        if clock_handler is None:
            self.clock = session.declare_subscriber(clock_key)
        else:
            self.clock = session.declare_subscriber(clock_key, clock_handler)
        self.poker = Poker(session, keys.tick, "tick-poker")
        self.to_coordinator = _done_publisher(session, keys.done(config.name))
        self.to_peers = _done_publisher(session, keys.peer_done(config.name)) if one_hop else None

    def close(self) -> None:
        self.poker.stop()


def _done_publisher(session: zenoh.Session, key: str) -> zenoh.Publisher:
    return session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK, express=True)


def join(session: zenoh.Session, keys: RunKeys, config: RunnerConfig, publishes: tuple[str, ...],
         subscribes: tuple[str, ...]) -> None:
    """Ask the coordinator to let this process take part; raise :class:`RunAborted` when
    refused or when no coordinator answers within ``config.join_timeout_s``."""
    request = JoinRequest(config.name, publishes, subscribes, os.getpid(), socket.gethostname())
    payload = request.encode()
    # a secure run: the join key of this name only, which its certificate may query
    key = f"{keys.join}/{config.name}" if config.connection.get("tls") else keys.join
    deadline = time.monotonic() + config.join_timeout_s
    while time.monotonic() < deadline:
        for reply in session.get(key, payload=payload, timeout=1.0):
            if reply.ok is None:
                continue
            answer = JoinReply.decode(reply.ok.payload.to_bytes())
            if not answer.accepted:
                raise RunAborted(f"coordinator refused {config.name!r}: {answer.reason}")
            return
        time.sleep(0.05)
    raise RunAborted(f"no coordinator answered within {config.join_timeout_s:.0f} s on {key}")


class Silence:
    """Raises :class:`RunAborted` when no clock message came for too long.

    The first wait (for tick 0, while everyone joins) is ``join_timeout_s``, later ones
    ``timeout_s``. Checked on the poker's visits only (:mod:`bridge.poker`), so the step
    loops never read the clock.

    Parameters
    ----------
    what : str
        What the loop waits for, for the message ("tick", "tick or done").
    term : TermRequest
        This process's stop signal, if any: leave as :class:`TermRequest` says.
    """

    def __init__(self, config: RunnerConfig, what: str, term: TermRequest) -> None:
        self.wait_s = config.join_timeout_s
        self.timeout_s = config.timeout_s
        self.what = what
        self.term = term
        self.seen_at_term: int | None = None  # clock messages at the first poke after it
        self.seen = 0
        self.since = time.monotonic()

    def check(self, n_seen: int, expected: int) -> None:
        """On a poke: ``n_seen`` clock messages so far, waiting for step ``expected``."""
        now = time.monotonic()
        term = self.term
        if term.at is not None:
            quiet = self.seen_at_term == n_seen
            if self.seen_at_term is None:
                self.seen_at_term = n_seen
            if quiet or now - term.at >= TERM_GRACE_S:
                raise RunAborted(f"stopped by {term.signal_name} at step {expected}")
        if n_seen != self.seen:
            self.seen, self.since = n_seen, now
            self.wait_s = self.timeout_s
        elif now - self.since > self.wait_s:
            raise RunAborted(
                f"no {self.what} for {self.wait_s:.0f} s while waiting for step {expected}: "
                "coordinator gone"
            )
