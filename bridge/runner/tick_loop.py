"""The tick path: a participant computes step ``k`` when tick ``k`` arrives.

:class:`TickStepper` follows the ticks one at a time, so a caller can hold a tick before
answering it: :func:`follow_ticks` (every participant process) answers each at once,
:class:`skyground.api.Simulation` on the multi-process bus when its caller steps.
"""

from __future__ import annotations

from collections.abc import Callable
from bridge.participant import StepInfo
from bridge.runner.config import RunAborted, RunnerConfig
from bridge.runner.link import ClockLink, Silence
from bridge.runner.step import StepTail, messages_of, read_tick
from bridge.schemas.clock import Message, TickKind, encode_tick


class Tick:
    """One step's tick as the participant takes it: the step, its input, whether it is the stop."""

    __slots__ = ("info", "messages", "stop")

    def __init__(self, info: StepInfo, messages: list[Message], stop: bool) -> None:
        self.info = info
        self.messages = messages
        self.stop = stop


class TickStepper:
    """Waits for the next tick (:meth:`next_tick`), computes its step and sends the done
    (:meth:`answer`), answers the stop tick (:meth:`finish`).

    The tick of a step without messages (the common case) is recognised by comparing its
    bytes with the one expected next, encoded while waiting for it, instead of decoding
    it. A tick of the step before is the coordinator's re-send: it missed the done, which
    is sent again.

    Parameters
    ----------
    on_poke : callable, optional
        Called on every visit of the poker while waiting (about every
        :data:`bridge.poker.POKE_S`); it may raise to give up the wait (the caller's own
        failure detection, e.g. its launcher process exited).
    """

    def __init__(self, config: RunnerConfig, link: ClockLink, tail: StepTail,
                 on_poke: Callable[[], None] | None = None) -> None:
        self.step_us = config.step_us
        self.tail = tail
        self.receive = link.clock.recv
        self.send = link.to_coordinator.put
        self.silence = Silence(config, "tick", link.term)
        self.on_poke = on_poke
        self.expected = 0  # the next step to compute
        self.last_done: bytes | None = None  # of step expected - 1
        self.n_ticks = 0  # clock messages received, for the silence check
        self.quiet_tick = encode_tick(0, 0, TickKind.STEP, [])

    def next_tick(self) -> Tick:
        """The tick of step :attr:`expected`, once it came.

        Raises
        ------
        RunAborted
            No tick for too long (:class:`~bridge.runner.link.Silence`), a bad tick, or a
            tick of a later step.
        """
        step_us = self.step_us
        while True:
            raw = self.receive().payload.to_bytes()
            if not raw:  # the poker
                self.silence.check(self.n_ticks, self.expected)
                if self.on_poke is not None:
                    self.on_poke()
                continue
            self.n_ticks += 1
            if raw == self.quiet_tick:
                return Tick(StepInfo(self.expected, self.expected * step_us, step_us), [], False)
            step, t_us, kind, blocks = read_tick(raw)
            if step == self.expected:
                return Tick(StepInfo(step, t_us, step_us), messages_of(blocks, self.tail.wanted), kind == TickKind.STOP)
            if step > self.expected:
                raise RunAborted(f"tick {step} arrived while expecting {self.expected}")
            if self.last_done is not None and step == self.expected - 1:
                self.send(self.last_done)

    def answer(self, tick: Tick) -> None:
        """Compute the step of ``tick`` (not the stop) and send its done."""
        self.last_done, _, _ = self.tail.step(tick.info, tick.messages, self.send)
        self.expected += 1
        self.quiet_tick = encode_tick(self.expected, self.expected * self.step_us, TickKind.STEP, [])

    def finish(self, tick: Tick) -> None:
        """Answer the stop tick ``tick``: the summary and the final done."""
        self.tail.finish(tick.info, tick.messages, self.send)


def follow_ticks(config: RunnerConfig, link: ClockLink, tail: StepTail) -> None:
    """Answer every tick with a done until the stop tick."""
    stepper = TickStepper(config, link, tail)
    while True:
        tick = stepper.next_tick()
        if tick.stop:
            stepper.finish(tick)
            return
        stepper.answer(tick)
