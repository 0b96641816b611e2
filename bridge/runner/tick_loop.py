"""The tick path: a participant computes step ``k`` when tick ``k`` arrives."""

from __future__ import annotations

from bridge.participant import StepInfo
from bridge.runner.config import RunAborted, RunnerConfig
from bridge.runner.link import ClockLink, Silence
from bridge.runner.step import StepTail, messages_of, read_tick
from bridge.schemas.clock import TickKind, encode_tick


def follow_ticks(config: RunnerConfig, link: ClockLink, tail: StepTail) -> None:
    """Answer every tick with a done until the stop tick.

    The tick of a step without messages (the common case) is recognised by comparing its
    bytes with the one expected next, encoded while waiting for it, instead of decoding
    it. A tick of the step before is the coordinator's re-send: it missed the done, which
    is sent again.
    """
    step_us = config.step_us
    send = link.to_coordinator.put
    silence = Silence(config, "tick", link.term)
    expected = 0  # the next step to compute
    last_done: bytes | None = None  # of step expected - 1
    n_ticks = 0  # clock messages received, for the silence check
    quiet_tick = encode_tick(0, 0, TickKind.STEP, [])
    while True:
        raw = link.clock.recv().payload.to_bytes()
        if not raw:  # the poker
            silence.check(n_ticks, expected)
            continue
        n_ticks += 1
        if raw == quiet_tick:
            info, messages = StepInfo(expected, expected * step_us, step_us), []
        else:
            step, t_us, kind, blocks = read_tick(raw)
            if step != expected:
                if step > expected:
                    raise RunAborted(f"tick {step} arrived while expecting {expected}")
                if last_done is not None and step == expected - 1:
                    send(last_done)
                continue
            info, messages = StepInfo(step, t_us, step_us), messages_of(blocks)
            if kind == TickKind.STOP:
                tail.finish(info, messages, send)
                return
        last_done, _, _ = tail.step(info, messages, send)
        expected += 1
        quiet_tick = encode_tick(expected, expected * step_us, TickKind.STEP, [])
