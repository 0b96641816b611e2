"""A kinematic body following scripted waypoints: moves without a flight controller.

For tests and channel scenarios where bodies only need to be somewhere at some time.
Scenario entry::

    [[participants]]
    name = "rover_b"
    module = "vehicles.scripted_participant"
    [participants.params]
    kind = "rover"                          # quadrotor | rover | base_station | sensor
    waypoints = [[0.0, 1.0, 0.0, 0.0],      # [t_s, x, y, z], m ENU, times increasing
                 [7.0, 8.0, 0.0, 0.0]]
    yaw_deg = 0.0                           # heading, deg from +x (ENU), constant

The position is the linear interpolation of the waypoints (held before the first and
after the last), the velocity the slope of the current segment. Like every vehicle it
publishes at step k the state at t_{k+1} = info.t_us + dt on ``state/<name>``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bridge.geometry import quaternion_from_euler_zyx
from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from bridge.schemas.clock import Message
from bridge.schemas.keys import state as state_key
from bridge.schemas.state import BodyKind, BodyState
from vehicles.params import check_position

_KINDS = {kind.name.lower(): kind for kind in BodyKind}  # quadrotor, rover, base_station, sensor


@dataclass(frozen=True)
class Waypoints:
    """A piecewise-linear path.

    Attributes
    ----------
    times_s : ndarray
        Strictly increasing times, s, shape (W,).
    positions : ndarray
        m, world ENU, shape (W, 3).
    """

    times_s: np.ndarray
    positions: np.ndarray

    @classmethod
    def from_rows(cls, rows: Sequence[Sequence[float]]) -> Waypoints:
        table = np.asarray(rows, dtype=float)
        if table.ndim != 2 or table.shape[1] != 4 or table.shape[0] < 1:
            raise ValueError("waypoints must be a list of [t_s, x, y, z] rows")
        if not np.all(np.isfinite(table)):
            raise ValueError("waypoints must be finite")
        if np.any(np.diff(table[:, 0]) <= 0.0):
            raise ValueError("waypoint times must be strictly increasing")
        return cls(table[:, 0], table[:, 1:])

    def sample(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Position (m, ENU, (3,)) and velocity (m/s, ENU, (3,)) at ``t_s``."""
        t, p = self.times_s, self.positions
        pos = np.array([np.interp(t_s, t, p[:, c]) for c in range(3)])
        if len(t) < 2 or t_s < t[0] or t_s >= t[-1]:
            return pos, np.zeros(3)
        seg = int(np.searchsorted(t, t_s, side="right")) - 1
        return pos, (p[seg + 1] - p[seg]) / (t[seg + 1] - t[seg])


@dataclass(frozen=True)
class Params:
    """Scenario parameters of a scripted body (see the module docstring)."""

    kind: str = param("rover", choices=tuple(_KINDS), doc="what the body is (its BodyKind)")
    waypoints: tuple[tuple[float, float, float, float], ...] = param(
        ((0.0, 0.0, 0.0, 0.0),), unit="s, m", doc="[t_s, x, y, z] rows, ENU, times strictly increasing")
    yaw_deg: float = param(0.0, unit="deg", ge=-360, le=360, doc="constant heading from +x (ENU)")
    system_id: int = param(0, ge=0, le=255, doc="MAVLink id reported in the state (0: none)")

    def __post_init__(self) -> None:
        Waypoints.from_rows(self.waypoints)  # refuses empty, non-finite or unordered rows
        for i, row in enumerate(self.waypoints):
            check_position(f"waypoints[{i}]", row[1:])

    def provides(self, name: str) -> dict[str, set]:
        return {"body": {name}}


class ScriptedBody:
    """Participant publishing the scripted pose of one body (see the module docstring)."""

    publishes = (state_key.template,)  # state/{name}: the SDK fills in the participant name
    subscribes: tuple[str, ...] = ()

    def __init__(self, context: ParticipantContext) -> None:
        params = context.params
        self.context = context
        self.kind = _KINDS[params.kind]
        self.path = Waypoints.from_rows(params.waypoints)
        self.attitude = quaternion_from_euler_zyx(0.0, 0.0, np.deg2rad(params.yaw_deg))
        self.system_id = params.system_id
        self.published = 0

    def _state(self, t_us: int) -> BodyState:
        pos, vel = self.path.sample(t_us * 1e-6)
        return BodyState(kind=self.kind, t_us=t_us, position=pos, velocity=vel,
                         attitude_q=self.attitude, on_ground=bool(pos[2] <= 0.0),
                         system_id=self.system_id)

    def step(self, info: StepInfo, inbox: Sequence[Message]) -> None:
        t_next = info.t_us + info.dt_us
        self.context.publish(state_key(self.context.name), self._state(t_next).encode())
        self.published += 1

    def finish(self, info: StepInfo, inbox: Sequence[Message]) -> dict:
        final = self._state(info.t_us)
        return {"published": self.published, "final_position": final.position}

    def close(self) -> None:
        pass


def create(context: ParticipantContext) -> ScriptedBody:
    return ScriptedBody(context)
