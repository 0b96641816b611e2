"""Lift mission participant: the Chapter 2 maneuver as its own client process on the bus.

Subscribes to the quadrotor's motion-capture samples ``mocap/<quad>`` and its MAVLink frames
``mav/<sysid>/out``; publishes SET_ATTITUDE_TARGET and commands on ``mav/<sysid>/in``
(see :mod:`mission.lift.client`), and at every step it logs, its state on
``mission/<name>/state`` (:func:`mission_state`: phase and mode, the CSV row, the
reference position) for the recording and the live view. At finish it writes ``<name>.csv`` (what it logged),
``<name>_z.png``, ``<name>_errors.png``, ``<name>_mass.png`` and returns the metrics of
:func:`mission.lift.metrics.summarize`.

Scenario parameters: :class:`Params`.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from dataclasses import dataclass
from pathlib import Path


from bridge.inbox import Inbox
from bridge.params import ParamError, nearest, param
from bridge.participant import ParticipantContext, StepInfo
from bridge.records import record_dict
from bridge.schemas.keys import mav_in, mav_out, mission_state_key, mocap as mocap_key, phase_key
from bridge.schemas.mission_state import MissionState
from bridge.schemas.mocap import MocapSample
from bridge.timeseries import TimeSeriesWriter
from mission.lift.client import ClientConfig, LiftClient, Phase
from mission.lift.geometric_client import GeometricLiftClient
from mission.lift.metrics import lift_series, summarize
from mission.lift.modes import LiftMode
from mission.lift.params import LiftParams, load_params
from mission.lift.place import PlaceClient, PlaceTable
from mission.lift.record import LiftRecord
from vehicles.params import MAX_MASS_KG, load_quadrotor_params

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the lift mission."""

    experiment: str = param("exp1", doc="experiment of lift.toml (exp1, exp2, exp3, unknown_mass, "
                            "no_estimator, ...): Sec. 2.5.2 and 2.6.3")
    quad: str = param("quad1", ref="body", doc="the quadrotor to fly (its mocap/<quad> stream)")
    system_id: int = param(1, ref="system_id", doc="its MAVLink system id")
    true_mass_kg: float | None = param(None, unit="kg", gt=0, le=MAX_MASS_KG, symbol="m_q + m_l",
                                       doc="true total mass, for the mass plot only (never used by the controller)")
    takeoff_s: float = param(3.0, unit="s", gt=0, doc="minimum-jerk climb to r_q0")
    settle_s: float = param(1.0, unit="s", ge=0, doc="hold at r_q0 before the maneuver")
    max_total_thrust_n: float | None = param(None, unit="N", gt=0, symbol="4 f_max",
                                             doc="thrust of normalized command 1 (default: the vehicle's)")
    plots: bool = param(True, doc="write the PNG figures")
    lift_toml: str | None = param(None, doc="controller and experiment parameters (default: the bundled lift.toml)")
    load_mass_kg: float | None = param(None, unit="kg", gt=0, le=MAX_MASS_KG, symbol="m_l",
                                       doc="the load mass the mission knows (default: lift.toml's)")
    place: PlaceTable | None = param(None, doc="after the lift, carry the load to a drop point, set it down "
                                     "and release it (mission.lift.place, docs/lift.md)")

    def __post_init__(self) -> None:
        experiments = load_params(self.lift_toml).experiments
        if self.experiment not in experiments:
            raise ParamError("experiment", f"unknown lift experiment {self.experiment!r}"
                             f"{nearest(self.experiment, sorted(experiments))}")
        if self.place is not None and experiments[self.experiment].controller != "cascade":
            raise ParamError("place", f"placing flies the cascade controller; experiment {self.experiment!r} "
                             "is geometric")
        if self.place is not None and self.place.pickup and not self.place.body:
            raise ParamError("place.body", "a pickup needs the body to hook (its mocap/<body> shows where it is)")

    def lift_params(self) -> LiftParams:
        """lift.toml's parameters with the load mass the scenario gave."""
        params = load_params(self.lift_toml)
        if self.load_mass_kg is None:
            return params
        return dataclasses.replace(params, load_mass=self.load_mass_kg,
                                   guards=dataclasses.replace(params.guards, load_mass=self.load_mass_kg))


def mission_state(t_us: int, row: LiftRecord) -> MissionState:
    """The lift mission's state at a step: ``PHASE/MODE`` (mode q of Sec. 2.3), every
    column of its CSV row, and the reference position r_q,des (2.23)-(2.31) as a point."""
    return MissionState(t_us, "lift", f"{Phase(row.phase).name}/{LiftMode(row.mode).name}",
                        record_dict(row), {"reference": (row.x_ref_m, row.y_ref_m, row.z_ref_m)})


class LiftParticipant:
    """The lift mission on the bus (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = context.params
        self.context = context
        self.params = p.lift_params()
        self.experiment = self.params.experiments[p.experiment]
        self.quad = p.quad
        self.system_id = p.system_id
        self.true_mass = p.true_mass_kg
        self.plots = p.plots
        thrust = p.max_total_thrust_n or load_quadrotor_params().max_total_thrust_n
        config = ClientConfig(target_system=self.system_id, max_total_thrust_n=thrust,
                              takeoff_s=p.takeoff_s, settle_s=p.settle_s, step_s=context.step_us * 1e-6)
        self._phase_key = None
        if p.place is not None:
            self.client = PlaceClient(self.params, self.experiment, config, p.place)
            self._phase_key = phase_key(context.name)
        elif self.experiment.controller == "geometric":
            self.client = GeometricLiftClient(self.params, self.experiment, config)
        else:
            self.client = LiftClient(self.params, self.experiment, config)
        self._mocap_key, self._mav_key = mocap_key(self.quad), mav_out(self.system_id)
        self._state_key = mission_state_key(context.name)
        self.publishes = (mav_in(self.system_id), self._state_key) + (() if self._phase_key is None
                                                                       else (self._phase_key,))
        self.subscribes = {self._mocap_key: MocapSample.decode, self._mav_key: None}
        self._body_key = None
        if p.place is not None and p.place.pickup:
            self._body_key = mocap_key(p.place.body)  # the body to hook, seen by its own mocap
            self.subscribes[self._body_key] = MocapSample.decode
        self.state: MocapSample | None = None
        self.rows: list[LiftRecord] = []
        self.series = TimeSeriesWriter(Path(context.out_dir) / f"{context.name}.csv", LiftRecord)

    def step(self, info: StepInfo, inbox: Inbox) -> None:
        self.state = inbox.latest(self._mocap_key, self.state)
        if self._body_key is not None:
            self.client.see_body(inbox.latest(self._body_key))
        out, row = self.client.step(info.t_us, self.state, inbox.payload(self._mav_key))
        if out:
            self.context.publish(mav_in(self.system_id), b"".join(out))
        if self._phase_key is not None:
            for event in self.client.take_events():
                self.context.publish(self._phase_key, event.encode())
        if row is not None:
            self.rows.append(row)
            self.context.publish(self._state_key, mission_state(info.t_us, row).encode())
            # the CSV row is written after the step's done is sent
            self.context.defer(functools.partial(self.series.write_record, row))

    def finish(self, info: StepInfo, inbox: Inbox) -> dict:
        s = lift_series(self.rows)
        start_us = self.client.t_lift0_us
        start_s = None if start_us is None else start_us / 1e6  # sim time, as every *_s
        experiment = self.client.experiment  # placing moves it to where the load was
        summary = {"experiment": experiment.name, **summarize(
            s, experiment.r_l0, experiment.height, self.params.cable_length,
            (self.params.quad_mass, self.params.load_mass), start_s)}
        summary.update(imu_samples=self.client.imu_used, imu_missing=self.client.imu_missing,
                       refused_commands=list(self.client.refused),
                       reached_lift_phase=bool(s.t.size))
        if start_s is not None:
            summary["maneuver_start_s"] = start_s
        if self._phase_key is not None:
            summary.update(self.client.summary())
        if self.plots and s.t.size:
            try:
                self.series.close()
                from mission.lift.plots import write_plots  # matplotlib only when plotting
                paths = write_plots(s, Path(self.context.out_dir), self.context.name, experiment.r_l0,
                                    experiment.height, self.true_mass, self.context.plot_format)
                summary["plots"] = [p.name for p in paths]
            except Exception:  # a plotting failure must not lose the summary
                log.exception("lift plots failed")
        return summary

    def close(self) -> None:
        self.series.close()


def create(context: ParticipantContext) -> LiftParticipant:
    return LiftParticipant(context)
