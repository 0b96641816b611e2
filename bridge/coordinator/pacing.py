"""Wall time: pacing at a real-time factor, progress shown now and then."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

Progress = Callable[[int, float], None]  # (completed steps, wall time of the step loop so far)
PROGRESS_EVERY_S = 0.1


class Pacer:
    """Holds step ``k`` until ``k * step / rtf`` after the loop's start; ``rtf`` 0: never.
    A user's stop (``stop`` set) ends the wait."""

    def __init__(self, rtf: float, step_us: int, stop: threading.Event, loop_start: float) -> None:
        self.rtf = rtf
        self.step_us = step_us
        self.stop = stop
        self.loop_start = loop_start

    def wait(self, step: int) -> None:
        if self.rtf > 0:
            delay = self.loop_start + step * self.step_us * 1e-6 / self.rtf - time.monotonic()
            if delay > 0:
                self.stop.wait(delay)


class ProgressShown:
    """Calls ``progress`` at most every :data:`PROGRESS_EVERY_S`."""

    def __init__(self, progress: Progress, started: float) -> None:
        self.progress = progress
        self.started = started
        self.last = 0.0

    def show(self, step: int) -> None:
        now = time.monotonic()
        if now - self.last > PROGRESS_EVERY_S:
            self.progress(step, now - self.started)
            self.last = now
