"""A participant for the role-taking tests: it reports the parameters it was mounted with,
how many steps it was stepped, and writes ``<name>.txt`` into its output folder."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bridge.params import param


@dataclass(frozen=True)
class Params:
    vehicle: str = param(ref="body")
    system_id: int = param(1, ge=1, le=255)
    drop_xy: tuple[float, float] = param((0.0, 0.0))
    team: tuple[str, ...] = param(())


class Probe:
    publishes = ()
    subscribes = ()

    def __init__(self, context) -> None:
        self.context, self.steps, self.closed = context, 0, False
        (Path(context.out_dir) / f"{context.name}.txt").write_text(context.params.vehicle)

    def step(self, info, inbox) -> None:
        self.steps += 1

    def finish(self, info, inbox) -> dict:
        p = self.context.params
        return {"vehicle": p.vehicle, "system_id": p.system_id, "drop_xy": list(p.drop_xy), "team": list(p.team),
                "steps": self.steps}


def create(context) -> Probe:
    return Probe(context)
