"""What every vehicle participant reads from its scenario table: how many, named how,
with which MAVLink ids, starting where, with which physics overrides."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bridge.participant import ParticipantContext
from bridge.timeseries import TimeSeriesWriter


@dataclasses.dataclass(frozen=True)
class Batch:
    """Identity of the vehicles one participant simulates.

    Attributes
    ----------
    names : list of str
        ``<name>`` for one vehicle, ``<name>-<i>`` for several.
    system_ids : list of int
        MAVLink system ids, counting up from the ``system_id`` parameter.
    positions : ndarray
        Start positions, m, ENU, shape (N, 3).
    yaw_rad : float
        Start heading, rad, ENU.
    """

    names: list[str]
    system_ids: list[int]
    positions: np.ndarray
    yaw_rad: float

    @property
    def count(self) -> int:
        return len(self.names)


def positions(params: dict, count: int) -> np.ndarray:
    """Start positions from ``position`` (spread 1 m apart along x) or ``positions``."""
    if "positions" in params:
        result = np.asarray(params["positions"], dtype=float)
    else:
        single = np.asarray(params.get("position", [0.0, 0.0, 0.0]), dtype=float)
        if single.shape != (3,):
            raise ValueError(f"position must be [x, y, z] in m, got {single.tolist()}")
        result = single + np.arange(count)[:, None] * np.array([1.0, 0.0, 0.0])
    if result.shape != (count, 3) or not np.all(np.isfinite(result)):
        raise ValueError(f"positions must be {count} finite [x, y, z] triples, got {result.tolist()}")
    return result


def read_batch(context: ParticipantContext) -> Batch:
    """The :class:`Batch` of a participant's ``count``, ``system_id``, position(s), ``yaw_deg``."""
    p = context.params
    count = int(p.get("count", 1))
    if count < 1:
        raise ValueError("count must be >= 1")
    names = [context.name] if count == 1 else [f"{context.name}-{i}" for i in range(count)]
    first_id = int(p.get("system_id", 1))
    return Batch(names, list(range(first_id, first_id + count)), positions(p, count),
                 float(np.deg2rad(float(p.get("yaw_deg", 0.0)))))


def with_overrides(params, overrides: dict | None):
    """Physics parameters with the scenario's ``physics`` table applied."""
    return dataclasses.replace(params, **overrides) if overrides else params


def open_series(context: ParticipantContext, names: Sequence[str], columns: Sequence[str]):
    """One CSV time series per vehicle, or None when ``timeseries = false``."""
    if not context.params.get("timeseries", True):
        return None
    out = Path(context.out_dir)
    return [TimeSeriesWriter(out / f"{name}.csv", columns) for name in names]
