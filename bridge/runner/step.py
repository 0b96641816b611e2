"""One step of a participant, the same in both step loops: its inbox, its computation, its tail.

The tail is what follows :meth:`bridge.participant.Mounted.step`: take the outbox, encode
the done, send it (the lockstep critical path ends there), mirror the messages for
observers, run the deferred file output, and count this thread's CPU in the step and in
the deferred work, and the whole process's CPU and peak memory (``summary.json`` ``cpu``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from bridge.participant import Mounted, StepInfo, SummaryError
from bridge.runner.config import RunAborted
from bridge.runner.mirror import Mirror
from bridge.summary import cpu_report, process_cpu_s, process_report
from bridge.schemas.clock import (
    RUNNER_SUMMARY_KEY,
    Message,
    SchemaError,
    block_messages,
    decode_tick,
    encode_done,
)

if TYPE_CHECKING:  # a participant process imports the recording only when it taps the run
    from bridge.recording import RunTap

Blocks = list[tuple[str, int, bytes]]  # (sender, n_messages, block), senders sorted by name


def read_tick(raw: bytes) -> tuple[int, int, int, Blocks]:
    """``(step, t_us, kind, blocks)`` of a tick; :class:`RunAborted` when malformed."""
    try:
        return decode_tick(raw)
    except SchemaError as exc:
        raise RunAborted(f"bad tick: {exc}") from exc


def messages_of(blocks: Blocks, wanted: Callable[[str], object] | None = None) -> list[Message]:
    """The messages of a step's sender blocks, in delivery order (``wanted``: only those
    whose key it answers truthy for; :func:`bridge.schemas.clock.decode_messages`)."""
    try:
        return block_messages(blocks, wanted) if blocks else []
    except SchemaError as exc:
        raise RunAborted(f"bad message block: {exc}") from exc


class StepTail:
    """Steps the participant and does what follows each step (see the module docstring).

    Parameters
    ----------
    participant : Mounted
        The participant of this process.
    mirror : Mirror or None
        Where to copy its messages for observers; None when the run mirrors nothing.
    recorder : RunTap or None
        Where every message of the run goes (``--record mcap`` and ``--view``, one
        participant of the run); it takes them after the done is sent, as deferred work.
    """

    def __init__(self, participant: Mounted, mirror: Mirror | None, recorder: RunTap | None = None) -> None:
        self.recorder = recorder
        self.participant = participant
        self.context = participant.context
        self.mirror = mirror
        self.step_ns = 0  # this thread's CPU in the participant's step
        self.deferred_ns = 0  # and in its deferred work
        self.process_cpu_at_start_s = process_cpu_s()  # imports and the participant's set-up left out
        # the messages of a tick worth decoding: those the participant routes, or every one
        # for the recording
        self.wanted = participant.router.route if recorder is None else None

    def step(self, info: StepInfo, messages: list[Message], send: Callable[[bytes], None],
             on_peers: bool = False) -> tuple[bytes, int, bytes]:
        """Compute step ``info.step`` on ``messages`` and ``send`` its done.

        ``on_peers``: the step was started holding every other done of the step before
        (``DONE_ON_PEERS``). Returns the done, and the message count and block it carries.
        """
        started = time.thread_time_ns()
        self.participant.step(info, messages)
        self.step_ns += time.thread_time_ns() - started
        n, block, outbox = self.context.take_outbox()
        done = encode_done(info.step, n, block, on_peers=on_peers)
        send(done)
        if outbox and self.mirror is not None:
            self.mirror.put(outbox)
        started = time.thread_time_ns()
        self.context.run_deferred()  # the participant's file output, off the critical path
        if self.recorder is not None:
            self.recorder.record(info.t_us, messages)
        self.deferred_ns += time.thread_time_ns() - started
        return done, n, block

    def finish(self, info: StepInfo, messages: list[Message], send: Callable[[bytes], None]) -> None:
        """Answer the stop tick: the summary, the last deferred work, the final done."""
        try:
            summary = self.participant.finish(info, messages)
        except SummaryError as exc:
            raise RunAborted(str(exc)) from exc
        self.context.run_deferred()
        if self.recorder is not None:
            self.recorder.record(info.t_us, messages)
            self.recorder.close()
        n, block, _ = self.context.take_outbox()
        summary[RUNNER_SUMMARY_KEY] = {"cpu": {**cpu_report(info.step, self.step_ns, self.deferred_ns),
                                               **process_report(self.process_cpu_at_start_s)}}
        send(encode_done(info.step, n, block, final=True, summary=summary))
