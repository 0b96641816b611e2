"""What a participant process is told: :class:`RunnerConfig`, handed over as JSON."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

from bridge.barrier import BarrierMode
from bridge.figure_files import DEFAULT_PLOT_FORMAT
from bridge.runner.faults import Faults
from bridge.schemas.clock import DEFAULT_EPOCH_US


class RunAborted(RuntimeError):
    """The run cannot go on for this participant (coordinator gone, refused, bad tick)."""


class BadParameters(ValueError):
    """The participant refused its scenario parameters."""


@dataclass(frozen=True)
class RunnerConfig:
    """Everything a participant process needs (the launcher writes it, docs/multihost.md).

    Attributes
    ----------
    barrier : BarrierMode
        ``TICK``: wait for the coordinator's tick every step; ``ONE_HOP``: also read the
        other participants' dones and start a granted step on them (docs/bus.md).
    faults : Faults or None
        Test-only fault injection (:mod:`bridge.runner.faults`); None in every real run.
    record : str
        ``"mcap"``: this participant records every message of the run into
        ``<out_dir>/run.mcap`` (:mod:`bridge.recording`); ``""`` (every other one): not.
    view_port : int
        This participant serves the run to Foxglove on this port (``--view``,
        :mod:`bridge.live_view`); 0 (every other one): not.
    epoch_us : int
        Unix time of sim time 0 of the recording and the live view, µs (the ``.tlog`` epoch,
        :func:`bridge.recording.run_epoch_us`).
    module_dir : str
        The absolute folder ``module`` was found in when the launcher checked the
        scenario (:mod:`bridge.modules`), so this process imports the same file; ``""``:
        importable as is.
    plot_format : str
        File type of the participant's figures (``--plot-format``, :mod:`bridge.figure_files`).
    """

    run_id: str
    name: str
    module: str
    params: dict
    seed: int
    step_us: int
    out_dir: str
    scenario: str
    participants: tuple[str, ...]
    connection: dict
    timeout_s: float = 10.0
    join_timeout_s: float = 30.0
    mirror_data: bool = True
    barrier: BarrierMode = BarrierMode.TICK
    faults: Faults | None = None
    record: str = ""
    module_dir: str = ""
    plot_format: str = DEFAULT_PLOT_FORMAT
    view_port: int = 0
    epoch_us: int = DEFAULT_EPOCH_US

    def to_json(self) -> str:
        raw = asdict(self)
        raw["faults"] = self.faults.to_json() if self.faults else None
        if not self.module_dir:  # an installed module: the config reads as before
            del raw["module_dir"]
        if self.plot_format == DEFAULT_PLOT_FORMAT:  # PNG figures: the config reads as before
            del raw["plot_format"]
        return json.dumps(raw, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> RunnerConfig:
        raw = json.loads(text)
        raw["participants"] = tuple(raw["participants"])
        raw["barrier"] = BarrierMode(raw.get("barrier", BarrierMode.TICK))
        faults = raw.get("faults")
        raw["faults"] = Faults.from_json(faults) if faults else None
        return cls(**raw)
