"""Placing the load: after the lift, carry it to a drop point, set it down, release it;
with ``pickup``, hook it first.

Placing a cable-suspended load on the ground is the extension Chapter 2 names as future
work (Sec. 2.7). :class:`PlaceClient` is the lift client (:class:`mission.lift.client.LiftClient`)
with four phases after its ``LIFT``, and with ``pickup`` one before it:

``PICKUP``
    For a quadrotor with an empty hook (vehicles.hook): the load is the body ``body``,
    seen in its own motion capture ``mocap/<body>``. The quadrotor climbs straight up to
    ``grab_height_m`` above the body's attachment point, flies level to above it, holds
    ``grab_settle_s`` and, once its mocap is within ``grab_aim_m`` of the point above the
    body, sends MAV_CMD_DO_GRIPPER grab; a denial is retried after another hold, up to
    ``grab_tries``, then the mission fails with the vehicle's reason. Caught, the cable
    slack, it flies to the experiment's r_q0 (relocated to the body) and the lift starts
    after ``settle_s``, as after the takeoff.

``CARRY``
    Once the lift's reference has rested at r_qf for :attr:`PlaceTable.lift_hold_s` (the
    load held at h, Raise), the reference carries the quadrotor along a minimum-jerk
    segment (2.30) -- the quintic of :func:`mission.kit.minimum_jerk.minimum_jerk`, per
    axis -- at its height to above the drop point, then holds ``swing_s`` for the load's
    swing to settle. The hybrid automaton keeps running (Raise: T = m_l g fed forward).
``LOWER``
    A second segment lowers the quadrotor to ``slack_m`` below the taut height over the
    drop point, r_drop + (l - slack_m) e3: the load touches the ground on the way down,
    (2.20) Raise -> Pull, and the cable goes slack, (2.17) Pull -> Setup. **Touchdown is
    detected from the load's motion capture** (the mission never measures the tension):
    the load seen within the (2.20) epsilon of its resting height, with the mission's
    automaton out of Raise, for ``touch_s``.
``RELEASE``
    MAV_CMD_DO_GRIPPER release through the vehicle client, tracked to its COMMAND_ACK.
    When accepted the load is placed: its mocap position, averaged from the touchdown to
    the ACK (it rests, nothing moves it), is the placement, its horizontal distance to the
    drop point the placement error.
``CLIMB``
    The quadrotor flies alone (the Setup controller with m_l = 0: the hook is open, the
    automaton no longer describes the system) ``climb_m`` up and holds there.

The mission's phase travels on the bus as :class:`bridge.schemas.team.PhaseEvent` (phase
``lift``): ``started`` when the maneuver starts (with ``pickup``, when the quadrotor sets
off for the body: the phase is flying from then on, and a team's timeline shows it), ``done``
when the load is placed, with ``placed_body``, ``placed_xy``, ``drop_xy``, ``error_m``;
``failed`` with the reason (the grab was refused, the load never lifted, never touched
down, or the release was refused).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from bridge.geometry import euler_zxy_from_rotation
from bridge.params import param
from bridge.schemas.mocap import MocapSample
from bridge.schemas.team import PhaseEvent
from mission.lift.cascade import CascadeInput, cascade_command, integrate_error
from mission.lift.client import ClientConfig, LiftClient, Phase
from mission.lift.modes import LiftMode
from mission.lift.params import Experiment, LiftParams
from mission.lift.record import LiftRecord, lift_record
from mission.lift.trajectory import LiftTrajectory, Segment, evaluate
from vehicles.mav.client import CommandStatus
from vehicles.params import load_rover_params

PHASE = "lift"
"""The PhaseEvent phase name of the lift mission."""


@dataclass(frozen=True)
class PlaceTable:
    """Where and how the lift mission places its load (the participant's ``place`` table)."""

    drop_xy: tuple[float, float] = param(unit="m", doc="drop point on the ground, ENU x y")
    body: str = param("", doc="the body the load is (a rover), reported in the PhaseEvent; empty: the quad's load")
    lift_hold_s: float = param(2.5, unit="s", ge=0, doc="hold at r_qf after the lift before carrying "
                               "(the lift's 'lifted' needs 2 s in the band)")
    carry_s: float = param(6.0, unit="s", gt=0, doc="minimum-jerk carry to above the drop point")
    swing_s: float = param(2.0, unit="s", ge=0, doc="hold above the drop point before lowering")
    lower_s: float = param(5.0, unit="s", gt=0, doc="minimum-jerk descent until the cable is slack")
    slack_m: float = param(0.1, unit="m", gt=0, le=1.0, doc="end of the descent below the taut height")
    touch_s: float = param(0.3, unit="s", ge=0, doc="load seen resting on the ground this long = touchdown")
    touch_timeout_s: float = param(4.0, unit="s", gt=0, doc="after the descent: no touchdown by then is a failure")
    climb_m: float = param(1.0, unit="m", gt=0, doc="climb after the release")
    climb_s: float = param(3.0, unit="s", gt=0, doc="duration of the climb")
    pickup: bool = param(False, doc="hook the body first with the vehicle's empty hook (vehicles.hook): "
                         "fly above it, GRAB, then lift")
    grab_height_m: float = param(0.8, unit="m", gt=0, doc="pickup: the quadrotor's height above the body's "
                                 "attachment point at the grab (below the cable length: the cable reaches)")
    approach_s: float = param(4.0, unit="s", gt=0, doc="pickup: level flight to above the body")
    grab_settle_s: float = param(1.0, unit="s", ge=0, doc="pickup: hold above the body before each grab")
    grab_aim_m: float = param(0.05, unit="m", gt=0, doc="pickup: grab once the mocap is this close (horizontal) "
                              "to above the body (the hook catches within 0.1 m)")
    grab_tries: int = param(3, ge=1, le=100, doc="pickup: grabs before the mission fails")
    body_radius_m: float | None = param(None, unit="m", ge=0, le=10, doc="pickup: height of the body's "
                                        "attachment point above its origin (default: half the rover model's height)")


def relocated(params: LiftParams, experiment: Experiment, r_l0: NDArray[np.float64]
              ) -> tuple[LiftParams, Experiment]:
    """The experiment moved to start from the load at ``r_l0`` (m, ENU): r_q0 keeps its
    offset from the load, so (2.6) holds as in the experiment."""
    r_l0 = np.asarray(r_l0, dtype=float)
    moved = replace(experiment, r_l0=r_l0, r_q0=r_l0 + (experiment.r_q0 - experiment.r_l0))
    return replace(params, experiments={**params.experiments, experiment.name: moved}), moved


class PlaceClient(LiftClient):
    """The lift client with the placing phases (see the module docstring).

    Attributes
    ----------
    events : list of PhaseEvent
        Events not yet published (the participant takes them each step).
    placed : dict or None
        The ``done`` event's detail once the load is placed.
    failure : str or None
        Why the placing failed.
    released_s : float or None
        Sim time the release was accepted, s.
    touchdown : dict or None
        ``t_s`` (sim time) and the quadrotor's mocap ``quad_xy`` (m) when the load was first
        seen resting: the load lands within its residual swing of the point below the
        quadrotor (docs/lift.md).
    """

    def __init__(self, params: LiftParams, experiment: Experiment, config: ClientConfig, plan: PlaceTable) -> None:
        super().__init__(params, experiment, config)
        self.plan = plan
        self.events: list[PhaseEvent] = []
        self.placed: dict | None = None
        self.failure: str | None = None
        self.released_s: float | None = None
        self._relocated = False
        self._lowered_t: float | None = None       # mission time the descent ends, s
        self._touch_since_t: float | None = None
        self._release: int | None = None
        self._climb: LiftTrajectory | None = None
        self._resting_xy: list[tuple[float, float]] = []
        self.touchdown: dict | None = None
        self.body_sample: MocapSample | None = None  # the body's own mocap (pickup)
        self._grab: int | None = None
        self._grab_after_us: int | None = None
        self.grabs = 0
        self.picked_up: dict | None = None

    def see_body(self, sample: MocapSample | None) -> None:
        """The body's newest motion-capture sample (``mocap/<body>``), before each step."""
        if sample is not None:
            self.body_sample = sample

    # --- before the maneuver ----------------------------------------------------------
    def _preflight(self, t_us: int, state: MocapSample) -> None:
        if self.plan.pickup:
            return self._preflight_pickup(t_us, state)
        if not self._relocated and state.load_position is not None:
            self._relocated = True
            self.params, self.experiment = relocated(self.params, self.experiment, state.load_position)
        super()._preflight(t_us, state)

    def _preflight_pickup(self, t_us: int, state: MocapSample) -> None:
        """Arm and OFFBOARD once the body is seen; then climb and fly to above it (PICKUP)."""
        self._setpoint(t_us, 0.0, 0.0, 0.0, 0.0, 0.0)
        if self.body_sample is None:
            return  # the load's point is not known yet
        if not self._relocated:
            self._relocated = True
            point = np.asarray(self.body_sample.position, dtype=float) + [0.0, 0.0, self._body_radius()]
            self.params, self.experiment = relocated(self.params, self.experiment, point)
        if self.link.advance():
            t0, start = t_us * 1e-6, np.asarray(state.position, dtype=float)
            grab = self.experiment.r_l0 + [0.0, 0.0, self.plan.grab_height_m]
            up = np.array([start[0], start[1], grab[2]])
            t_level = t0 + self.config.takeoff_s
            self._takeoff = LiftTrajectory((Segment(t0, self.config.takeoff_s, start, up),
                                            Segment(t_level, self.plan.approach_s, up, grab)))
            self._grab_after_us = round((t_level + self.plan.approach_s + self.plan.grab_settle_s) * 1e6)
            self.phase = Phase.PICKUP
            self._event(t_us, "started", {"body": self.plan.body, "drop_xy": list(self.plan.drop_xy),
                                          "pickup": True})

    def _body_radius(self) -> float:
        if self.plan.body_radius_m is not None:
            return self.plan.body_radius_m
        return 0.5 * load_rover_params().height_m

    # --- flying -----------------------------------------------------------------------
    def _fly(self, t_us: int, state: MocapSample, force: NDArray[np.float64] | None) -> LiftRecord:
        if self.phase == Phase.CLIMB:
            return self._fly_alone(t_us, state, force)
        before = self.phase
        row = super()._fly(t_us, state, force)
        if before == Phase.TAKEOFF and self.phase == Phase.LIFT and not self.plan.pickup:
            self._event(t_us, "started", {"body": self.plan.body, "drop_xy": list(self.plan.drop_xy)})
        if self.phase == Phase.PICKUP and self.failure is None:
            self._watch_pickup(t_us, row)
        elif self.phase not in (Phase.TAKEOFF, Phase.PICKUP) and self.failure is None:
            self._advance(t_us, row)
        return row

    def _watch_pickup(self, t_us: int, row: LiftRecord) -> None:
        """Grab when settled above the body; caught, fly to r_q0 and hand over to the lift."""
        if self._grab is None:
            above = self.experiment.r_l0[:2]
            aim = float(np.hypot(row.x_m - above[0], row.y_m - above[1]))
            if t_us >= self._grab_after_us and aim <= self.plan.grab_aim_m:
                self._grab, self.grabs = self.mav.grab_gripper(), self.grabs + 1
            return
        result = self.mav.result(self._grab)
        if result.status is CommandStatus.PENDING:
            return
        self._grab = None
        if not result.accepted:
            said = [s.text for s in self.mav.statustexts if s.text.startswith("Gripper")]
            why = said[-1] if said else f"MAV_RESULT {result.result}"
            if self.grabs >= self.plan.grab_tries:
                return self._fail(t_us, f"the gripper grab was {result.status.value} {self.grabs} times ({why})")
            self._grab_after_us = t_us + round(self.plan.grab_settle_s * 1e6)
            return
        t0, here = t_us * 1e-6, np.array([row.x_ref_m, row.y_ref_m, row.z_ref_m])
        self._takeoff = LiftTrajectory((Segment(t0, self.config.takeoff_s, here, self.experiment.r_q0),))
        self.t_lift0_us = t_us + round((self.config.takeoff_s + self.config.settle_s) * 1e6)
        self.picked_up = {"t_s": round(t_us / 1e6, 6), "grabs": self.grabs,
                          "quad_xy": [round(row.x_m, 6), round(row.y_m, 6)]}
        self.phase = Phase.TAKEOFF

    def _advance(self, t_us: int, row: LiftRecord) -> None:
        t, memory, plan = row.t_after_start_s, self.memory, self.plan
        if self.phase == Phase.LIFT and t >= memory.trajectory.t_end + plan.lift_hold_s:
            if memory.mode != LiftMode.RAISE:
                return self._fail(t_us, f"the load was not lifted (mode {memory.mode.name} at the carry)")
            self.memory = replace(memory, trajectory=self._carry_and_lower(memory.trajectory, t))
            self.phase = Phase.CARRY
        elif self.phase == Phase.CARRY and t >= self._lowered_t - plan.lower_s:
            self.phase = Phase.LOWER
        elif self.phase == Phase.LOWER:
            self._watch_touchdown(t_us, t, row)
        elif self.phase == Phase.RELEASE:
            self._watch_release(t_us, t, row)

    def _carry_and_lower(self, lift: LiftTrajectory, t: float) -> LiftTrajectory:
        """The lift's segments, then the carry and the descent (mission time ``t`` on)."""
        plan, cable = self.plan, self.params.cable_length
        r_qf = lift.segments[-1].p_end
        above = np.array([plan.drop_xy[0], plan.drop_xy[1], r_qf[2]])
        lowered = np.array([plan.drop_xy[0], plan.drop_xy[1], self.memory.z_l0 + cable - plan.slack_m])
        t_lower = t + plan.carry_s + plan.swing_s
        self._lowered_t = t_lower + plan.lower_s
        return LiftTrajectory(lift.segments + (Segment(t, plan.carry_s, r_qf, above),
                                               Segment(t_lower, plan.lower_s, above, lowered)))

    def _watch_touchdown(self, t_us: int, t: float, row: LiftRecord) -> None:
        """Touchdown from the load's mocap: at its resting height, out of Raise, ``touch_s``."""
        resting = (abs(row.load_z_m - self.memory.z_l0) <= self.params.guards.ground_epsilon
                   and self.memory.mode != LiftMode.RAISE)
        if not resting:
            self._touch_since_t, self._resting_xy = None, []
            if t > self._lowered_t + self.plan.touch_timeout_s:
                self._fail(t_us, f"the load did not touch the ground within {self.plan.touch_timeout_s:g} s "
                           f"of the descent's end (load at z = {row.load_z_m:.3f} m)")
            return
        if self._touch_since_t is None:
            self._touch_since_t = t
            self.touchdown = {"t_s": round(row.t_s, 6), "quad_xy": [round(row.x_m, 6), round(row.y_m, 6)]}
        self._resting_xy.append((row.load_x_m, row.load_y_m))
        if t - self._touch_since_t >= self.plan.touch_s - 1e-9:
            self._release = self.mav.release_gripper()
            self.phase = Phase.RELEASE

    def _watch_release(self, t_us: int, t: float, row: LiftRecord) -> None:
        self._resting_xy.append((row.load_x_m, row.load_y_m))
        result = self.mav.result(self._release)
        if result.status is CommandStatus.PENDING:
            return
        if not result.accepted:
            return self._fail(t_us, f"the gripper release was {result.status.value} (MAV_RESULT {result.result})")
        self.released_s = t_us / 1e6
        drop = np.array(self.plan.drop_xy, dtype=float)
        # the load rests (no sliding): its mocap samples since touchdown, averaged
        placed = np.mean(self._resting_xy, axis=0)
        self.placed = {"placed_body": self.plan.body, "placed_xy": [round(float(v), 6) for v in placed],
                       "drop_xy": [float(v) for v in drop],
                       "error_m": round(float(np.linalg.norm(placed - drop)), 6)}
        self._event(t_us, "done", self.placed)
        start = np.array([row.x_ref_m, row.y_ref_m, row.z_ref_m])
        self._climb = LiftTrajectory((Segment(t, self.plan.climb_s, start, start + [0.0, 0.0, self.plan.climb_m]),))
        self.phase = Phase.CLIMB

    def _fly_alone(self, t_us: int, state: MocapSample, force: NDArray[np.float64] | None) -> LiftRecord:
        """The quadrotor without its load: the Setup controller (T = 0, m_l = 0) on the climb."""
        obs = self._observation(t_us, state, force)
        ref = evaluate(self._climb, obs.t)
        gains = self.params.cascade.with_switching(True)
        integral = None
        if self.experiment.integral_action:
            integral = integrate_error(self.memory.error_integral, ref.position, obs.r_q, obs.dt, gains)
            self.memory = replace(self.memory, error_integral=integral)
        cmd = cascade_command(
            CascadeInput(obs.r_q, obs.v_q, obs.rotation, obs.r_l, obs.a_l, LiftMode.SETUP, self._last_thrust,
                         self.params.quad_mass, 0.0, self.params.gravity),
            ref.position, ref.velocity, ref.acceleration, gains, integral)
        self._last_thrust = cmd.thrust
        yaw = euler_zxy_from_rotation(cmd.rotation)[2]
        self._setpoint(t_us, cmd.roll, cmd.pitch, yaw, cmd.yaw_rate, cmd.thrust)
        return lift_record(t_us / 1e6, obs.t, self.phase, LiftMode.SETUP, obs.r_q, obs.v_q, obs.r_l, ref.position,
                           ref.velocity, math.nan, 0.0, False, cmd, obs.a_q)

    # --- events -----------------------------------------------------------------------
    def _event(self, t_us: int, event: str, detail: dict) -> None:
        self.events.append(PhaseEvent(PHASE, event, t_us / 1e6, detail))

    def _fail(self, t_us: int, reason: str) -> None:
        self.failure = reason
        self._event(t_us, "failed", {"reason": reason, "body": self.plan.body})

    def take_events(self) -> list[PhaseEvent]:
        """The events since the last call, in order."""
        events, self.events = self.events, []
        return events

    def summary(self) -> dict:
        """The placing's part of summary.json."""
        placed = self.placed or {}
        return {
            "placed": self.placed is not None,
            "placed_body": self.plan.body,
            "drop_xy_m": [float(v) for v in self.plan.drop_xy],
            "placed_xy_m": placed.get("placed_xy"),
            "placement_error_m": placed.get("error_m"),
            "t_placed_s": self.released_s,
            "touchdown": self.touchdown,
            "place_failure": self.failure,
            **({"picked_up": self.picked_up, "grabs": self.grabs} if self.plan.pickup else {}),
        }
