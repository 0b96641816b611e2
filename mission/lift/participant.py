"""Lift mission participant: the Chapter 2 maneuver as its own client process on the bus.

Subscribes to the quadrotor's mocap state ``state/<quad>`` and its MAVLink frames
``mav/<sysid>/out``; publishes SET_ATTITUDE_TARGET and commands on ``mav/<sysid>/in``
(see :mod:`mission.lift.client`). At finish it writes ``<name>.csv`` (what it logged),
``<name>_z.png``, ``<name>_errors.png``, ``<name>_mass.png`` and returns the metrics of
:func:`mission.lift.metrics.summarize`.

Scenario parameters
-------------------
experiment : str
    Experiment in ``mission/lift/lift.toml`` (exp1, exp2, exp3, unknown_mass, no_estimator).
quad : str
    Name of the quadrotor participant (default "quad1").
system_id : int
    Its MAVLink system id (default 1).
true_mass_kg : float
    m_q + m_l of the rig, for the mass plot only (never used by the controller).
takeoff_s, settle_s : float
    Climb to r_q0 and hold before the maneuver, s (defaults 3 and 1).
plots : bool
    Write the PNG figures (default true).
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import Message
from bridge.schemas.keys import mav_in, mav_out, state as state_key
from bridge.schemas.state import BodyState
from bridge.timeseries import TimeSeriesWriter
from mission.lift.client import ClientConfig, LiftClient, LogRow
from mission.lift.metrics import lift_series, summarize
from mission.lift.params import load_params
from vehicles.params import load_quadrotor_params

log = logging.getLogger(__name__)
COLUMNS = (
    "t_s", "phase", "mode", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps",
    "x_ref_m", "y_ref_m", "z_ref_m", "vx_ref_mps", "vy_ref_mps", "vz_ref_mps",
    "load_x_m", "load_y_m", "load_z_m", "mass_estimate_kg", "load_mass_used_kg",
    "estimator_active", "roll_cmd_rad", "pitch_cmd_rad", "yaw_rate_cmd_radps", "thrust_cmd_n",
    "ax_mps2", "ay_mps2", "az_mps2",
)


def _floats(vector) -> list[float]:
    """The elements as Python floats: ``tolist()`` for arrays (no numpy scalar each)."""
    if isinstance(vector, np.ndarray) and vector.dtype == np.float64:
        return vector.tolist()
    return [float(v) for v in vector]


class LiftParticipant:
    """The lift mission on the bus (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = dict(context.params)
        self.context = context
        self.params = load_params(p.get("lift_toml"))
        name = str(p.get("experiment", "exp1"))
        if name not in self.params.experiments:
            raise ValueError(f"unknown lift experiment {name!r}; known: {sorted(self.params.experiments)}")
        self.experiment = self.params.experiments[name]
        self.quad = str(p.get("quad", "quad1"))
        self.system_id = int(p.get("system_id", 1))
        self.true_mass = p.get("true_mass_kg")
        self.plots = bool(p.get("plots", True))
        config = ClientConfig(
            target_system=self.system_id,
            max_total_thrust_n=float(p.get("max_total_thrust_n", load_quadrotor_params().max_total_thrust_n)),
            takeoff_s=float(p.get("takeoff_s", 3.0)), settle_s=float(p.get("settle_s", 1.0)),
            step_s=context.step_us * 1e-6,
        )
        self.client = LiftClient(self.params, self.experiment, config)
        self.publishes = (mav_in(self.system_id),)
        self.subscribes = (state_key(self.quad), mav_out(self.system_id))
        self._state_key, self._mav_key = state_key(self.quad), mav_out(self.system_id)
        self.state: BodyState | None = None
        self.rows: list[LogRow] = []
        self.series = TimeSeriesWriter(Path(context.out_dir) / f"{context.name}.csv", COLUMNS)

    def _take(self, inbox: Sequence[Message]) -> bytes:
        frames = []
        for message in inbox:
            if message.key == self._state_key:
                self.state = BodyState.decode(message.payload)
            elif message.key == self._mav_key:
                frames.append(message.payload)
        return b"".join(frames)

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        frames = self._take(inbox)
        out, row = self.client.step(info.t_us, self.state, frames)
        if out:
            self.context.publish(mav_in(self.system_id), b"".join(out))
        if row is not None:
            self.rows.append(row)
            self.context.defer(functools.partial(self._write_row, row))

    def _write_row(self, row: LogRow) -> None:
        """One CSV row, written after the step's done is sent (ParticipantContext.defer)."""
        c = row.command
        self.series.write((
            row.t_s, int(row.phase), int(row.mode), *_floats(row.r_q), *_floats(row.v_q),
            *_floats(row.r_ref), *_floats(row.v_ref), *_floats(row.r_l),
            float(row.mass_estimate), float(row.load_mass_used), bool(row.estimator_active),
            float(c.roll), float(c.pitch), float(c.yaw_rate), float(c.thrust), *_floats(row.a_q),
        ))

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        s = lift_series(self.rows)
        summary = {"experiment": self.experiment.name, **summarize(s, self.experiment.r_l0, self.experiment.height)}
        summary.update(imu_samples=self.client.imu_used, imu_missing=self.client.imu_missing,
                       refused_commands=list(self.client.refused),
                       reached_lift_phase=bool(s.t.size))
        if self.plots and s.t.size:
            try:
                self.series.close()
                from mission.lift.plots import write_plots  # matplotlib only when plotting
                paths = write_plots(s, Path(self.context.out_dir), self.context.name, self.experiment.r_l0,
                                    self.experiment.height, self.true_mass, self.experiment.name)
                summary["plots"] = [p.name for p in paths]
            except Exception:  # a plotting failure must not lose the summary
                log.exception("lift plots failed")
        return summary

    def close(self) -> None:
        self.series.close()


def create(context: ParticipantContext) -> LiftParticipant:
    return LiftParticipant(context)
