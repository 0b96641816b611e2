"""A tiny bus mission: arm one quadrotor over ``mav/<sysid>/in`` and get it airborne.

Arms at ``arm_at_s`` and, once the arm is accepted, ``method`` ``"takeoff"`` sends
NAV_TAKEOFF to ``altitude_m`` above home (AUTO_TAKEOFF, then Hold), while ``"offboard"``
switches to OFFBOARD, having streamed level setpoints of normalized ``thrust`` every step
from t = 0; the stream stops at ``stream_until_s`` and the vehicle's setpoint-loss
failsafe (COM_OF_LOSS_T of simulated time) takes over. Trusted bus traffic (no signing),
like a companion computer; the client and its frame pump are the flight kit's
:class:`mission.kit.link.OffboardLink` (its arm and takeoff are this module's own sequence).
"""

from __future__ import annotations

from dataclasses import dataclass

from bridge.params import param
from bridge.participant import ParticipantContext, StepInfo
from mission.kit.link import OffboardLink
from vehicles.mav.px4_modes import FlightMode


@dataclass(frozen=True)
class Params:
    """Scenario parameters (see the module docstring)."""

    system_id: int = param(1, ge=1, le=255, ref="system_id", doc="MAVLink system id of the quadrotor")
    method: str = param("takeoff", choices=("takeoff", "offboard"), doc="how to get airborne")
    arm_at_s: float = param(0.5, unit="s", ge=0, doc="when to arm")
    altitude_m: float = param(1.0, unit="m", gt=0, doc="takeoff altitude above home (takeoff)")
    thrust: float = param(0.4, ge=0, le=1, doc="normalized thrust of the setpoints (offboard)")
    stream_until_s: float = param(2.0, unit="s", ge=0, doc="when the setpoints stop (offboard)")


class TakeoffHold:
    """The mission participant (see the module docstring)."""

    def __init__(self, context: ParticipantContext) -> None:
        self.context, self.p = context, context.params
        self.link = OffboardLink(self.p.system_id, context)
        self.mav = self.link.mav
        self.publishes, self.subscribes = self.link.publishes, self.link.subscribes
        self.sent_setpoints, self.last_setpoint_us = 0, -1
        self._arm = self._airborne = None

    def step(self, info: StepInfo, inbox) -> None:
        t, p, mav = info.t_us, self.p, self.mav
        self.link.receive_from(inbox, t)
        if p.method == "offboard" and t < round(p.stream_until_s * 1e6):
            mav.attitude_setpoint(t, 0.0, 0.0, yaw_rate=0.0, thrust=p.thrust)
            self.sent_setpoints, self.last_setpoint_us = self.sent_setpoints + 1, t
        if self._arm is None and t >= round(p.arm_at_s * 1e6):
            self._arm = mav.arm()
        elif self._airborne is None and self._arm is not None and mav.result(self._arm).accepted:
            takeoff = p.method == "takeoff"
            self._airborne = mav.takeoff(p.altitude_m) if takeoff else mav.set_mode(FlightMode.OFFBOARD)
        self.link.send()

    def finish(self, info: StepInfo, inbox) -> dict:
        return {
            "method": self.p.method,
            "acks": {str(a.command): a.result for a in sorted(self.mav.acks, key=lambda a: a.command)},
            "commands": {str(r.command): r.status.value for r in self.mav.results()},
            "setpoints_sent": self.sent_setpoints,
            "last_setpoint_s": self.last_setpoint_us / 1e6,
        }


def create(context: ParticipantContext) -> TakeoffHold:
    return TakeoffHold(context)
