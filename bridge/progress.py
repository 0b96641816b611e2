"""A count of finished items as one line on standard error, rewritten in place.

``skyground trials`` (seeds run by child processes) and the coalition sweeps (trials run
in process) both show it; a run's own sim-time bar is ``bridge.launcher.ProgressBar``.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

BAR_WIDTH = 30


@dataclass
class CountProgress:
    """``label [####------] done/total unit, <failed> failed, <running> running, elapsed s``.

    ``failed`` and ``running`` are shown when a caller counts them (trials does; an
    in-process sweep has nothing running beside it and nothing that fails apart).
    """

    total: int
    enabled: bool
    label: str
    unit: str = "trials"
    done: int = 0
    failed: int | None = None
    running: int | None = None
    start: float = field(default_factory=time.monotonic)

    def show(self) -> None:
        if not self.enabled:
            return
        filled = int(BAR_WIDTH * self.done / self.total) if self.total else BAR_WIDTH
        words = [f"{self.done}/{self.total} {self.unit}"]
        if self.failed is not None:
            words.append(f"{self.failed} failed")
        if self.running is not None:
            words.append(f"{self.running} running")
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'-' * (BAR_WIDTH - filled)}] "
                         f"{', '.join(words)}, {time.monotonic() - self.start:7.1f} s")
        sys.stderr.flush()

    def tick(self) -> None:
        """One more item done."""
        self.done += 1
        self.show()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()
