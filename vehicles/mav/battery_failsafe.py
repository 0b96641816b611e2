"""PX4's battery warning levels and the failsafe action each asks for (pure functions).

PX4's battery library grades the state of charge against BAT_LOW_THR, BAT_CRIT_THR and
BAT_EMERGEN_THR (``Battery::determineWarning``: below a threshold is that level), and the
commander's failsafe maps the level through COM_LOW_BAT_ACT to an action
(``Failsafe::fromBatteryWarningActParam``, PX4 v1.14):

=================  ========  ===========  ===========
COM_LOW_BAT_ACT    low       critical     emergency
=================  ========  ===========  ===========
0 Warning          warn      warn         warn
1 Return           warn      Return       Return
2 Land             warn      Land         Land
3 Return, Land     warn      Return       Land
=================  ========  ===========  ===========

PX4 documents 0, 2 and 3 (1 is still handled by its code, so here too). The commander
(:mod:`vehicles.mav.commander`) applies the action; the words are PX4's event texts.
"""

from __future__ import annotations

import enum
import math

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.px4_modes import FlightMode


class BatteryWarning(enum.IntEnum):
    """PX4 ``battery_status.warning``: how low the charge is."""

    NONE = 0
    LOW = 1
    CRITICAL = 2
    EMERGENCY = 3


WARN, RETURN, LAND = "warn", "return", "land"
_ACTIONS = {  # COM_LOW_BAT_ACT -> (action at critical, action at emergency)
    0: (WARN, WARN), 1: (RETURN, RETURN), 2: (LAND, LAND), 3: (RETURN, LAND)}
LEVEL_WORDS = {BatteryWarning.LOW: "low battery level", BatteryWarning.CRITICAL: "critical battery level",
               BatteryWarning.EMERGENCY: "emergency battery level"}
"""The cause of a battery failsafe, as PX4's ``failsafe_cause_t`` names it."""
WARNING_TEXTS = {  # PX4's events when the action is only a warning (FailsafeBase::notifyUser)
    BatteryWarning.LOW: (mavlink.MAV_SEVERITY_WARNING, "Low battery level, return advised"),
    BatteryWarning.CRITICAL: (mavlink.MAV_SEVERITY_CRITICAL, "Critical battery level, land now"),
    BatteryWarning.EMERGENCY: (mavlink.MAV_SEVERITY_EMERGENCY, "Emergency battery level, land immediately"),
}


def battery_warning(remaining: float, low: float, critical: float, emergency: float) -> BatteryWarning:
    """The level of a state of charge ``remaining`` (fraction; NaN: no battery, NONE)."""
    if math.isnan(remaining):
        return BatteryWarning.NONE
    if remaining < emergency:
        return BatteryWarning.EMERGENCY
    if remaining < critical:
        return BatteryWarning.CRITICAL
    if remaining < low:
        return BatteryWarning.LOW
    return BatteryWarning.NONE


def battery_action(level: BatteryWarning, low_bat_act: int) -> str:
    """The failsafe action (``"warn"``, ``"return"``, ``"land"``) of ``level`` under
    COM_LOW_BAT_ACT ``low_bat_act`` (an unknown value warns, as PX4's switch falls through)."""
    if level < BatteryWarning.CRITICAL:
        return WARN
    at_critical, at_emergency = _ACTIONS.get(int(low_bat_act), (WARN, WARN))
    return at_critical if level is BatteryWarning.CRITICAL else at_emergency


def action_mode(action: str, enterable: tuple[FlightMode, ...], multicopter: bool) -> FlightMode:
    """The mode that carries out ``action`` ("return" or "land") on a vehicle that may enter
    ``enterable``: Return or Land where the vehicle has them, else Hold (a rover stops)."""
    if action == RETURN and FlightMode.AUTO_RTL in enterable:
        return FlightMode.AUTO_RTL
    if multicopter:
        return FlightMode.AUTO_LAND
    return FlightMode.AUTO_LOITER
