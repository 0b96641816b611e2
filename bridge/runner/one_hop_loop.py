"""The one-hop barrier: a participant starts a granted step on the other participants' dones.

Reads ticks and the peers' dones from one FIFO. Step ``k`` starts on tick ``k``, or, when
``k`` is below the horizon the coordinator granted (a ``GRANT`` tick), as soon as every
other participant's done ``k-1`` is in: the inbox is then built from those dones and this
participant's own block exactly as the coordinator builds tick ``k`` (senders sorted by
name, each in publication order), so both ways deliver the same messages. A peer cannot
get more than one step ahead (it needs this participant's done too), so two slots hold
the peers' dones: of the step before and of the current one.

Every done goes to the peers. The coordinator gets every done until the first grant,
after a tick and after a ``REPORT`` request; under a grant only every
``CHECKPOINT_STEPS``-th and the one before the horizon (without peers: every done). A
``REPORT`` request is answered with the last two dones, the newer one marked.
"""

from __future__ import annotations

from bridge.participant import StepInfo
from bridge.runner.config import RunAborted, RunnerConfig
from bridge.runner.link import ClockLink, Silence
from bridge.runner.step import StepTail, messages_of, read_tick
from bridge.schemas.clock import CHECKPOINT_STEPS, SchemaError, TickKind, as_answer, decode_done
from bridge.schemas.keys import RunKeys


class OneHopLoop:
    """Takes part under the one-hop barrier until the stop tick (see the module docstring)."""

    def __init__(self, config: RunnerConfig, keys: RunKeys, link: ClockLink, tail: StepTail) -> None:
        self.me = config.name
        self.names = sorted(config.participants)
        self.peers = {keys.peer_done(name): name for name in self.names if name != self.me}
        self.tick_key = keys.tick
        self.step_us = config.step_us
        self.receive = link.clock.recv
        if config.faults is not None:  # tests only: drop the dones of a peer "out of reach"
            self.receive = config.faults.deafen(self.receive, self.me, keys.peer_done)
        self.to_coordinator = link.to_coordinator.put
        self.to_peers = link.to_peers.put if self.peers else None
        self.tail = tail
        self.silence = Silence(config, "tick or done", link.term)
        self.n_seen = 0  # clock messages received, for the silence check
        self.expected = 0  # the next step to compute
        self.horizon = 0  # steps below it may start on the others' dones
        self.dense = True  # the coordinator gets every done (no grant in force) or checkpoints
        self.before: dict[str, tuple[int, bytes]] = {}  # peers' dones of step expected - 1
        self.current: dict[str, tuple[int, bytes]] = {}  # peers' dones of step expected (early)
        self.own: tuple[int, bytes] = (0, b"")  # this participant's block of step expected - 1
        self.last_done: bytes | None = None  # of step expected - 1
        self.prior_done: bytes | None = None  # of step expected - 2

    def run(self) -> None:
        while True:
            sample = self.receive()
            key = str(sample.key_expr)
            peer = self.peers.get(key)
            if peer is not None:
                self._on_peer_done(peer, sample.payload.to_bytes())
            elif key == self.tick_key:
                if self._on_tick(sample.payload.to_bytes()):
                    return
            else:
                continue  # a stranger's
            self._step_on_dones()

    def _on_peer_done(self, peer: str, data: bytes) -> None:
        self.n_seen += 1
        try:
            step, n, block, final, _ = decode_done(data)
        except SchemaError as exc:
            raise RunAborted(f"bad done from {peer!r}: {exc}") from exc
        if final:
            return
        if step == self.expected - 1:
            self.before[peer] = (n, block)
        elif step == self.expected:
            self.current[peer] = (n, block)
        elif step > self.expected:
            raise RunAborted(f"done {step} of {peer!r} arrived while at step {self.expected}")

    def _on_tick(self, raw: bytes) -> bool:
        """Handle a tick (or the poker's empty sample); whether the run is over."""
        if not raw:
            self.silence.check(self.n_seen, self.expected)
            return False
        self.n_seen += 1
        step, t_us, kind, blocks = read_tick(raw)
        if kind == TickKind.GRANT:
            self.horizon = max(self.horizon, step)
            self.dense = False
        elif kind == TickKind.REPORT:
            self.dense = True
            if self.prior_done is not None:
                self.to_coordinator(self.prior_done)
            if self.last_done is not None:
                self.to_coordinator(as_answer(self.last_done))
        elif step == self.expected:
            self.dense = True
            on_peers = step > 0 and len(self.before) == len(self.peers)
            info = StepInfo(step, t_us, self.step_us)
            if kind == TickKind.STOP:
                self.tail.finish(info, messages_of(blocks, self.tail.wanted), self.to_coordinator)
                return True
            self._step(info, messages_of(blocks, self.tail.wanted), on_peers)
        elif step > self.expected:
            raise RunAborted(f"tick {step} arrived while expecting {self.expected}")
        else:
            self.dense = True
            if self.last_done is not None and step == self.expected - 1:
                self.to_coordinator(self.last_done)  # the coordinator missed it: again
        return False

    def _step_on_dones(self) -> None:
        """Every step the peers' dones and the horizon allow, in a row."""
        while 0 < self.expected < self.horizon and len(self.before) == len(self.peers):
            self.before[self.me] = self.own
            blocks = [(name, *self.before[name]) for name in self.names if self.before[name][0]]
            info = StepInfo(self.expected, self.expected * self.step_us, self.step_us)
            self._step(info, messages_of(blocks, self.tail.wanted), True)

    def _step(self, info: StepInfo, messages: list, on_peers: bool) -> None:
        """Compute step ``expected``; the dones and blocks move on by one step."""
        done, n, block = self.tail.step(info, messages, self._send, on_peers)
        self.prior_done, self.last_done, self.own = self.last_done, done, (n, block)
        self.expected += 1
        self.before, self.current = self.current, {}

    def _send(self, done: bytes) -> None:
        """Send the done of step ``expected`` to the peers and, when due, the coordinator."""
        step = self.expected
        if self.to_peers is None:
            self.to_coordinator(done)
            return
        self.to_peers(done)
        if self.dense or step % CHECKPOINT_STEPS == 0 or step + 1 >= self.horizon:
            self.to_coordinator(done)
