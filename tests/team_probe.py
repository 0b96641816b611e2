"""A participant for the role-taking tests: it reports the parameters it was mounted with,
how many steps it was stepped, and writes ``<name>.txt`` into its output folder; with
``phase_events`` it publishes its own ``started`` at its first step (and ``done`` at
``done_at_step``), as a phase module that drives the chain itself (the lift's placing mode,
the mule's delivery) does."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bridge.params import param
from bridge.schemas.team import PhaseEvent, phase_key


@dataclass(frozen=True)
class Params:
    vehicle: str = param(ref="body")
    system_id: int = param(1, ge=1, le=255)
    drop_xy: tuple[float, float] = param((0.0, 0.0))
    team: tuple[str, ...] = param(())
    phase_events: bool = param(False)
    done_at_step: int = param(-1, doc="with phase_events: publish done at this step of its own (-1: never)")


class Probe:
    subscribes = ()

    def __init__(self, context) -> None:
        self.context, self.steps = context, 0
        self.publishes = (phase_key("{name}"),) if context.params.phase_events else ()
        (Path(context.out_dir) / f"{context.name}.txt").write_text(context.params.vehicle)

    def step(self, info, inbox) -> None:
        if self.publishes and self.steps in (0, self.context.params.done_at_step):
            event = "started" if self.steps == 0 else "done"
            self.context.publish(phase_key(self.context.name), PhaseEvent("probe", event, info.t_s).encode())
        self.steps += 1

    def finish(self, info, inbox) -> dict:
        p = self.context.params
        return {"vehicle": p.vehicle, "system_id": p.system_id, "drop_xy": list(p.drop_xy), "team": list(p.team),
                "steps": self.steps}


def create(context) -> Probe:
    return Probe(context)
