"""The commander: arming, flight mode and failsafe decisions of one vehicle (pure state).

Mirrors what PX4's commander does for the subset skyground simulates: it decides, and
only decides. Each decision is a :class:`~vehicles.mav.control_mode.ControlMode` record
(armed, mode, failsafe) and STATUSTEXT events; entering a mode tells the navigator
(:class:`NavigatorPort`, PX4's ``on_activation``), which owns every target. All times are
sim microseconds passed in by the caller; nothing here reads a clock.

Failsafes decided here: offboard setpoint loss (COM_OF_LOSS_T, COM_OBL_RC_ACT) and the
battery (BAT_LOW_THR, BAT_CRIT_THR, BAT_EMERGEN_THR, COM_LOW_BAT_ACT, COM_FAIL_ACT_T; levels
and actions in :mod:`vehicles.mav.battery_failsafe`), from the snapshot's
``battery_remaining`` (NaN: no battery, never a failsafe).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.battery_failsafe import (LEVEL_WORDS, WARN, WARNING_TEXTS, BatteryWarning, action_mode,
                                           battery_action, battery_warning)
from vehicles.mav.control_mode import ControlMode
from vehicles.mav.offboard import OffboardSetpoints
from vehicles.mav.params_protocol import ParamTable
from vehicles.mav.profile import VehicleProfile
from vehicles.mav.px4_modes import FlightMode, mode_name
from vehicles.mav.types import VehicleSnapshot

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = mavlink.MAV_RESULT_DENIED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
WARNING = mavlink.MAV_SEVERITY_WARNING
CRITICAL = mavlink.MAV_SEVERITY_CRITICAL
INFO = mavlink.MAV_SEVERITY_INFO


class NavigatorPort(Protocol):
    """What the commander needs of the navigator: the plan to check, and being told."""

    @property
    def mission(self) -> Sequence:
        """The stored mission plan."""

    def activate(self, mode: FlightMode, armed: bool) -> None:
        """``mode`` was entered."""

    def capture_hold(self) -> None:
        """Hold where the vehicle is now."""

    def reposition(self, position_m: np.ndarray, yaw_rad: float) -> None:
        """Hold at a point (DO_REPOSITION; NaN entries keep the current one)."""

    def takeoff_altitude(self, up_m: float) -> float | None:
        """The altitude a takeoff to ``up_m`` climbs to; None when not above the vehicle."""

    def set_hold_altitude(self, up_m: float) -> None:
        """Take off to ``up_m``."""


class Commander:
    """Arming, mode and failsafe state behind one MAVLink endpoint.

    Parameters
    ----------
    profile : VehicleProfile
        What kind of vehicle it commands (modes it may enter, whether it flies).
    params : ParamTable
        Live parameter table (COM_OF_LOSS_T, COM_OBL_RC_ACT, COM_DISARM_LAND, ... read on use).
    offboard : OffboardSetpoints
        The offboard setpoints (only their age is read: COM_OF_LOSS_T).
    navigator : NavigatorPort
        Told of every mode entry; asked for the mission plan before Mission starts.
    events : list, optional
        Where (MAV_SEVERITY, text) STATUSTEXT events go.

    Attributes
    ----------
    armed, mode, failsafe
        The decision (:meth:`control_mode`).
    battery_warning : BatteryWarning
        The battery's level at the last :meth:`observe`.
    arming_checks : list of callable
        Each gives why arming is refused, or None (PX4's preflight checks).
    mission_checks : list of callable
        Each gives, for the mission items, why Mission may not start, or None.
    """

    def __init__(self, profile: VehicleProfile, params: ParamTable, offboard: OffboardSetpoints,
                 navigator: NavigatorPort, events: list[tuple[int, str]] | None = None) -> None:
        self.profile = profile
        self.params = params
        self.offboard = offboard
        self._navigator = navigator
        self.armed = False
        self.mode = FlightMode.AUTO_LOITER
        self.failsafe = False
        self.events = [] if events is None else events
        self.snapshot: VehicleSnapshot | None = None
        self._landed_since_us: int | None = None
        self._airborne = False
        self._entry = 0  # mode entries so far (ControlMode.entry)
        self.battery_warning = BatteryWarning.NONE
        self._battery_mode: FlightMode | None = None  # the battery failsafe's mode, while it holds
        self._battery_due_us: int | None = None  # when a delayed (COM_FAIL_ACT_T) battery action is taken
        self.arming_checks: list[Callable[[], str | None]] = [self._battery_arming_refusal]
        self.mission_checks: list[Callable[[Sequence], str | None]] = []

    def _param(self, name: str, default: float) -> float:
        return self.params.value_or(name, default)

    def _setpoints_fresh(self, t_us: int) -> bool:
        return self.offboard.fresh(t_us, self._param("COM_OF_LOSS_T", 1.0))

    def _enter(self, mode: FlightMode) -> None:
        self.mode = mode
        self._entry += 1
        self._navigator.activate(mode, self.armed)

    # --- inputs -------------------------------------------------------------------
    def observe(self, t_us: int, snapshot: VehicleSnapshot, takeoff_reached: bool = False) -> None:
        """Take the newest ground truth and the navigator's news; runs takeoff completion,
        landing auto-disarm and the setpoint-loss failsafe."""
        self.snapshot = snapshot
        if snapshot.landed:
            self._landed_since_us = t_us if self._landed_since_us is None else self._landed_since_us
        else:
            self._landed_since_us = None
            self._airborne = self._airborne or self.armed
        if self.mode is FlightMode.AUTO_TAKEOFF and takeoff_reached:
            self.mode = FlightMode.AUTO_LOITER  # keeps the takeoff point as hold target
            self.events.append((INFO, "Takeoff complete, holding"))
        disarm_after = self._param("COM_DISARM_LAND", -1.0)
        if (self.armed and self._airborne and disarm_after > 0.0
                and self._landed_since_us is not None
                and t_us - self._landed_since_us >= disarm_after * 1e6):
            self.armed = False
            self.events.append((INFO, "Disarmed by landing"))
            if self._battery_mode is not None:  # PX4: a disarmed vehicle is in no failsafe (HEARTBEAT STANDBY)
                self.failsafe, self._battery_mode, self._battery_due_us = False, None, None
        self._battery_failsafe(t_us, snapshot.battery_remaining)
        self.tick(t_us)

    def tick(self, t_us: int) -> None:
        """Offboard setpoint-loss failsafe: no setpoint for COM_OF_LOSS_T sim seconds."""
        if self.mode is not FlightMode.OFFBOARD or self._setpoints_fresh(t_us):
            return
        self.failsafe = True
        action = int(self._param("COM_OBL_RC_ACT", 5))
        if action in (6, 7):
            self.armed = False
            self._enter(FlightMode.AUTO_LOITER)
        elif action == 4 and self.profile.multicopter:
            self._enter(FlightMode.AUTO_LAND)
        else:  # Position/Altitude/Manual need RC, absent in simulation: PX4 falls back to Hold
            self._enter(FlightMode.AUTO_LOITER)
        self.events.append((CRITICAL, f"Failsafe: offboard control lost, {mode_name(self.mode)}"
                            + (" and disarmed" if action in (6, 7) else "")))

    def _battery_failsafe(self, t_us: int, remaining: float) -> None:
        """PX4's battery failsafe: on a worse level while armed, warn or take COM_LOW_BAT_ACT's
        action, the first one after COM_FAIL_ACT_T in Hold (a later one at once, as PX4 clears
        the delay once in a failsafe); a battery never recovers, so neither does the failsafe."""
        level = battery_warning(remaining, self._param("BAT_LOW_THR", 0.15), self._param("BAT_CRIT_THR", 0.07),
                                self._param("BAT_EMERGEN_THR", 0.05))
        worse, self.battery_warning = level > self.battery_warning, max(level, self.battery_warning)
        if worse and self.armed:
            action = battery_action(level, self._param("COM_LOW_BAT_ACT", 0))
            if action == WARN:
                self.events.append(WARNING_TEXTS[level])
            else:
                first = self._battery_mode is None
                self._battery_mode = action_mode(action, self.profile.enterable_modes, self.profile.multicopter)
                delay_us = round(self._param("COM_FAIL_ACT_T", 5.0) * 1e6)
                if first and self.mode is not self._battery_mode and delay_us > 0:
                    self._battery_due_us = t_us + delay_us
                    if self.mode is not FlightMode.AUTO_LOITER:
                        self._enter(FlightMode.AUTO_LOITER)
                    self.events.append((CRITICAL, f"Failsafe activated: entering Hold for {delay_us / 1e6:g} seconds"))
                elif self._battery_due_us is None:  # no delay running: act now
                    self._battery_due_us = t_us
                self.failsafe = True
        if self._battery_due_us is not None and t_us >= self._battery_due_us and self.armed:
            self._battery_due_us = None
            if self.mode is not self._battery_mode:
                self._enter(self._battery_mode)
            self.events.append((CRITICAL, f"Failsafe: {LEVEL_WORDS[self.battery_warning]}, "
                                f"{mode_name(self._battery_mode)}"))

    def _battery_refusal(self, mode: FlightMode) -> str | None:
        """Why ``mode`` may not be entered now: while armed under a battery failsafe, only its
        own mode (and Land) may be (PX4 would let a mode switch take over: see docs/mavlink.md)."""
        if not self.armed or self._battery_mode is None or mode in (self._battery_mode, FlightMode.AUTO_LAND):
            return None
        return f"{mode_name(mode)} denied: {LEVEL_WORDS[self.battery_warning]}"

    def _battery_arming_refusal(self) -> str | None:
        """PX4's preflight battery check: no arming at a critical or emergency level."""
        if self.battery_warning >= BatteryWarning.CRITICAL:
            return LEVEL_WORDS[self.battery_warning]
        return None

    def _refuse(self, mode: FlightMode) -> bool:
        """Whether the battery failsafe refuses entering ``mode`` (and say so)."""
        denied = self._battery_refusal(mode)
        if denied is not None:
            self.events.append((CRITICAL, denied))
        return denied is not None

    # --- commands (return MAV_RESULT) ------------------------------------------------
    def arm(self, t_us: int, arm: bool, force: bool) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM."""
        if arm:
            if self.armed:
                return ACCEPTED
            if self.mode is FlightMode.OFFBOARD and not self._setpoints_fresh(t_us) and not force:
                self.events.append((CRITICAL, "Arming denied: offboard signal lost"))
                return REJECTED
            denied = None if force else next(filter(None, (check() for check in self.arming_checks)), None)
            if denied is not None:
                self.events.append((CRITICAL, f"Arming denied: {denied}"))
                return REJECTED
            self.armed, self._airborne = True, False
            self._battery_mode = self._battery_due_us = None  # a new flight: PX4 acts on worse levels only
            if self.mode.holds_position:
                self._navigator.capture_hold()
            if self.mode in (FlightMode.AUTO_MISSION, FlightMode.AUTO_RTL):
                self._enter(self.mode)
            self.events.append((INFO, "Armed by external command"))
            return ACCEPTED
        if not self.armed:
            return ACCEPTED
        landed = self.snapshot is None or self.snapshot.landed
        if not landed and not force:
            self.events.append((CRITICAL, "Disarming denied: not landed"))
            return REJECTED
        self.armed = False
        self.events.append((INFO, "Disarmed by external command"))
        return ACCEPTED

    def set_mode(self, t_us: int, mode: FlightMode) -> int:
        """MAV_CMD_DO_SET_MODE / SET_MODE with a PX4 custom mode."""
        if mode not in self.profile.enterable_modes:
            self.events.append((CRITICAL, f"Switching to {mode_name(mode)} is currently not available"))
            return REJECTED
        if self._refuse(mode):
            return REJECTED
        if mode is FlightMode.OFFBOARD and not self._setpoints_fresh(t_us):
            self.events.append((CRITICAL, "Switching to Offboard is currently not available"))
            return REJECTED
        if mode is FlightMode.AUTO_TAKEOFF:
            return self.takeoff(t_us, math.nan)
        mission = self._navigator.mission
        if mode is FlightMode.AUTO_MISSION and not mission:
            self.events.append((CRITICAL, "Mission rejected: no valid mission available"))
            return REJECTED
        if mode is FlightMode.AUTO_MISSION:
            denied = next(filter(None, (check(mission) for check in self.mission_checks)), None)
            if denied is not None:
                self.events.append((CRITICAL, denied))
                return REJECTED
        if mode is FlightMode.AUTO_RTL and not self.armed:
            self.events.append((CRITICAL, "Return denied: disarmed"))
            return REJECTED
        if mode is not self.mode:
            self._enter(mode)
        self.failsafe = self.armed and self._battery_mode is not None  # a battery failsafe holds on
        if self.failsafe:  # its mode or Land, entered by command: that is the failsafe's now
            self._battery_mode, self._battery_due_us = mode, None
        return ACCEPTED

    def takeoff(self, t_us: int, up_m: float) -> int:
        """MAV_CMD_NAV_TAKEOFF to ``up_m`` (ENU z, m; NaN: MIS_TAKEOFF_ALT above here)."""
        if not self.profile.multicopter:
            return UNSUPPORTED
        if not self.armed or self.snapshot is None:
            self.events.append((CRITICAL, "Takeoff denied: disarm or no state"))
            return REJECTED
        if self._refuse(FlightMode.AUTO_TAKEOFF):
            return REJECTED
        target = self._navigator.takeoff_altitude(up_m)
        if target is None:
            self.events.append((WARNING, "Takeoff denied: altitude below vehicle"))
            return DENIED
        self._enter(FlightMode.AUTO_TAKEOFF)
        self._navigator.set_hold_altitude(target)
        self.failsafe = False
        return ACCEPTED

    def reposition(self, t_us: int, position_m: np.ndarray, yaw_rad: float) -> int:
        """MAV_CMD_DO_REPOSITION: Hold at ``position_m`` (ENU; NaN entries: keep), ``yaw_rad``."""
        if not self.profile.multicopter:
            return UNSUPPORTED
        if not self.armed or self.snapshot is None:
            self.events.append((CRITICAL, "Reposition denied: disarmed"))
            return REJECTED
        if self._refuse(FlightMode.AUTO_LOITER):
            return REJECTED
        self._enter(FlightMode.AUTO_LOITER)
        self._navigator.reposition(position_m, yaw_rad)
        self.failsafe = False
        return ACCEPTED

    def land(self, t_us: int) -> int:
        """MAV_CMD_NAV_LAND at the current horizontal position."""
        return self.set_mode(t_us, FlightMode.AUTO_LAND) if self.profile.multicopter else UNSUPPORTED

    # --- outputs ----------------------------------------------------------------------
    def landed_state(self) -> int:
        """MAV_LANDED_STATE for EXTENDED_SYS_STATE."""
        if self.snapshot is None or self.snapshot.landed:
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        if self.mode is FlightMode.AUTO_TAKEOFF:
            return mavlink.MAV_LANDED_STATE_TAKEOFF
        if self.mode is FlightMode.AUTO_LAND:
            return mavlink.MAV_LANDED_STATE_LANDING
        return mavlink.MAV_LANDED_STATE_IN_AIR

    def control_mode(self, t_us: int) -> ControlMode:
        """The decision at ``t_us`` (runs the setpoint-loss failsafe first)."""
        self.tick(t_us)
        return ControlMode(self.armed, self.mode, self.failsafe, self._entry)
