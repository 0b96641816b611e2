"""Point-mass ground receiver participant: (4.12) with a turn-rate profile, on ``state/<name>``.

Scenario entry::

    [[participants]]
    name = "rx"
    module = "vehicles.point_mass_receiver_participant"
    params = { position = [0.0, 0.0, 0.0], yaw_deg = 45.0, speed_m_s = 12.0,
               turn = { amplitude_rad_s = 0.4, period_s = 8.0 } }

No MAVLink and no physics limits: the dissertation's receiver (Sec. 4.2.1), which a small
ground robot cannot be (12 m/s; the OctoRoACH does 0.5 m/s, ``vehicles.rover_participant``).
Like every vehicle it publishes at step k its state at t_{k+1} as a ``ROVER`` body (the
channel service places its radio and, in ``auto`` mode, points its optical receiver up);
the angular rate it reports is omega(t_{k+1}), the rate it turns at from that instant.
With ``start_key`` it stands still at its start pose until a message arrives on that key
(the tracking mission's ``mission/<name>/start`` after placing the transmitter, Fig. 4.11
per seed) and its time origin is the step it arrives.
Writes ``<name>.csv`` (:class:`vehicles.records.PointMassReceiverRecord`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import Message
from bridge.schemas.keys import state as state_key
from bridge.schemas.state import BodyKind, BodyState
from bridge.timeseries import TimeSeriesWriter
from vehicles.records import PointMassReceiverRecord
from vehicles import point_mass_receiver as model
from vehicles.params import check_position


@dataclass(frozen=True)
class TurnTable:
    """``turn``: the turn-rate profile omega(t) (vehicles.point_mass_receiver.TurnProfile)."""

    amplitude_rad_s: float = param(0.4, unit="rad/s", symbol="omega (4.12)",
                                   doc="amplitude A of omega(t) = A sin(2 pi t / T + phase) (chosen)")
    period_s: float = param(8.0, unit="s", gt=0, doc="period T (chosen)")
    phase_rad: float = param(0.0, unit="rad", doc="phase at t = 0")


@dataclass(frozen=True)
class Params:
    """Scenario parameters of the point-mass receiver (module docstring)."""

    position: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="m", doc="start, ENU")
    yaw_deg: float = param(45.0, unit="deg", ge=-360, le=360, symbol="theta_0",
                           doc="start heading from +x (Sec. 4.2.5: 45)")
    speed_m_s: float = param(12.0, unit="m/s", ge=0, le=1000, symbol="v (4.12)", doc="constant speed (Sec. 4.2.5)")
    turn: TurnTable = param(default_factory=TurnTable, doc="turn-rate profile")
    start_key: str | None = param(None, doc="wait at the start pose until a message arrives on this key "
                                  "(e.g. mission/track/start); absent: move from t = 0")
    timeseries: bool = param(True, doc="write <name>.csv")

    def __post_init__(self) -> None:
        check_position("position", self.position)

    def provides(self, name: str) -> dict[str, set]:
        return {"body": {name}}


class PointMassReceiver:
    """The receiver on the bus (module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        p = context.params
        self.context = context
        self.key = state_key(context.name)
        self.publishes = (self.key,)
        self.subscribes = (p.start_key,) if p.start_key else ()
        self.t0_us: int | None = None if p.start_key else 0
        self.profile = model.TurnProfile(p.turn.amplitude_rad_s, p.turn.period_s, p.turn.phase_rad)
        self.speed = p.speed_m_s
        self.z = float(p.position[2])
        self.x = np.array([p.position[0], p.position[1], math.radians(p.yaw_deg)], dtype=float)
        self.dt_s = context.step_us * 1e-6
        self.distance = 0.0
        self.series = (TimeSeriesWriter(Path(context.out_dir) / f"{context.name}.csv", PointMassReceiverRecord)
                       if p.timeseries else None)

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        if self.t0_us is None and len(inbox):
            self.t0_us = info.t_us   # the start message of the previous step: move from now on
        t_next = info.t_us + info.dt_us
        if self.t0_us is None:
            speed, omega = 0.0, 0.0
        else:
            self.x = model.step(self.x, self.profile.omega((info.t_us - self.t0_us) * 1e-6), self.speed, self.dt_s)
            self.distance += self.speed * self.dt_s
            speed, omega = self.speed, self.profile.omega((t_next - self.t0_us) * 1e-6)
        theta = float(self.x[2])
        body = BodyState(
            BodyKind.ROVER, t_next, np.array([self.x[0], self.x[1], self.z]),
            np.array([speed * math.cos(theta), speed * math.sin(theta), 0.0]),
            np.array([math.cos(0.5 * theta), 0.0, 0.0, math.sin(0.5 * theta)]),
            np.array([0.0, 0.0, omega]), np.array([-speed * omega * math.sin(theta),
                                                   speed * omega * math.cos(theta), 0.0]),
            armed=True, on_ground=True)
        self.context.publish(self.key, body.encode())
        if self.series:
            self.series.write_record(PointMassReceiverRecord(t_next / 1e6, float(self.x[0]), float(self.x[1]),
                                                             theta, omega))

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        return {"final_state": [round(float(v), 6) for v in self.x], "distance_m": round(self.distance, 6),
                "started_s": None if self.t0_us is None else self.t0_us / 1e6}

    def close(self) -> None:
        if self.series:
            self.series.close()


def create(context: ParticipantContext) -> PointMassReceiver:
    return PointMassReceiver(context)
