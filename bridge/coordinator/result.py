"""What a run did, and how it failed."""

from __future__ import annotations

from dataclasses import dataclass, field


class CoordinatorError(RuntimeError):
    """The run cannot go on. ``step`` is the step that could not complete."""

    def __init__(self, message: str, step: int) -> None:
        super().__init__(message)
        self.step = step


@dataclass
class RunResult:
    """What a finished (or failed) run did (``summary.json`` ``barrier`` has the counts)."""

    steps: int = 0
    summaries: dict[str, dict] = field(default_factory=dict)
    wall_time_s: float = 0.0
    loop_wall_s: float = 0.0
    stopped_by_user: bool = False
    ticks_sent: int = 0  # step and stop ticks (fewer than steps under the one-hop barrier)
    grants_sent: int = 0
    report_requests: int = 0  # REPORT ticks (checkpoints stalled, or a failure to name)
    dones_received: int = 0  # fewer than steps x participants when following checkpoints
    refused: dict[str, int] = field(default_factory=dict)  # secure run: dones refused, by claimed sender
