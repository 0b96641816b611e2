"""Ping-pong: participants exchanging stamped messages, to prove the lockstep contract.

Every step each participant publishes a seeded random number (1 to ``burst``) of stamped
messages on ``ping/<name>``, and checks what it receives from the others: every message
of step k must arrive at step k+1 (none late, none early), every sequence number exactly
once and in order. Its summary counts what it received per sender, the violations, and a
SHA-256 digest of the received messages in delivery order, so two runs can be compared.

Test-only parameters: ``hang_at_step`` (stop answering), ``kill_self_at_step`` (SIGKILL
itself), ``work_us`` (busy work per step).
"""

from __future__ import annotations

import hashlib
import os
import signal
import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass

from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import Message

_PING = struct.Struct("<QQI d")  # step, t_us, index within step, value


@dataclass(frozen=True)
class Params:
    """Scenario parameters of a pingpong participant (see the module docstring)."""

    burst: int = param(3, ge=1, doc="at most this many messages a step (seeded draw from 1)")
    work_us: int = param(0, ge=0, unit="us", doc="CPU burned a step (a busy loop)")
    hang_at_step: int | None = param(None, ge=0, doc="test only: stop answering at this step")
    kill_self_at_step: int | None = param(None, ge=0, doc="test only: SIGKILL itself at this step")


class PingPong:
    """A pingpong participant (see the module docstring)."""

    publishes = ("ping/{name}",)
    subscribes = ("ping/*",)

    def __init__(self, context: ParticipantContext) -> None:
        self.context = context
        params = context.params
        self.burst = params.burst
        self.hang_at_step = params.hang_at_step
        self.kill_self_at_step = params.kill_self_at_step
        self.work_us = params.work_us
        self.rng = context.rng("ping")
        self.digest = hashlib.sha256()
        self.received: dict[str, int] = {}
        self.next_seq: dict[str, int] = {}
        self.sent = 0
        self.late = 0
        self.out_of_order = 0

    def _check(self, step: int, inbox: Sequence[Message]) -> None:
        for message in inbox:
            sent_step, _t_us, _index, _value = _PING.unpack(message.payload)
            if sent_step != step - 1:
                self.late += 1
            expected = self.next_seq.get(message.sender, 0)
            if message.seq != expected:
                self.out_of_order += 1
            self.next_seq[message.sender] = message.seq + 1
            self.received[message.sender] = self.received.get(message.sender, 0) + 1
            self.digest.update(message.sender.encode() + message.key.encode() + message.payload)

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        if info.step == self.kill_self_at_step:
            os.kill(os.getpid(), signal.SIGKILL)
        if info.step == self.hang_at_step:
            while True:
                time.sleep(1.0)
        self._check(info.step, inbox)
        if self.work_us:
            end = time.perf_counter() + self.work_us * 1e-6
            while time.perf_counter() < end:
                pass
        for index in range(int(self.rng.integers(1, self.burst + 1))):
            value = float(self.rng.standard_normal())
            payload = _PING.pack(info.step, info.t_us, index, value)
            self.context.publish(f"ping/{self.context.name}", payload)
            self.sent += 1

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        self._check(info.step, inbox)
        return {
            "sent": self.sent,
            "received": dict(sorted(self.received.items())),
            "received_total": sum(self.received.values()),
            "late": self.late,
            "out_of_order": self.out_of_order,
            "digest": self.digest.hexdigest(),
        }


def create(context: ParticipantContext) -> PingPong:
    return PingPong(context)
