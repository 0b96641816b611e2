"""What a ground station observes of each vehicle, and when it stops counting on one.

:class:`LossWatch` holds one passive :class:`vehicles.mav.client.VehicleClient` per vehicle
(it reads ``mav/<sysid>/out`` and never sends a frame), fed every step. A vehicle is lost
at the first of (the reason says which, and what telemetry showed it):

1. HEARTBEAT ``system_status`` MAV_STATE_CRITICAL or MAV_STATE_EMERGENCY (PX4 after a
   failsafe), with the mode it reports (Land after a battery failsafe);
2. a STATUSTEXT containing "failsafe" (PX4's "Failsafe: battery ...");
3. SYS_STATUS ``battery_remaining`` at or below ``battery_min`` (default PX4's BAT_CRIT_THR,
   7 %);
4. disarmed after it was seen armed, while its phase is not done (a vehicle that landed and
   disarmed before finishing what it was doing);
5. no HEARTBEAT for more than ``silence_s`` (default 3 s: three missed beats of PX4's 1 Hz).

Only telemetry: never the ground-truth ``state/*`` keys, which a real team does not have.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from pymavlink.dialects.v20 import common as mavlink

from vehicles.mav.client import Battery, Heartbeat, StatusText, VehicleClient

CRITICAL_STATES = {mavlink.MAV_STATE_CRITICAL: "MAV_STATE_CRITICAL", mavlink.MAV_STATE_EMERGENCY: "MAV_STATE_EMERGENCY"}
BATTERY_MIN = 0.07  # PX4 BAT_CRIT_THR default
SILENCE_S = 3.0
PLANNER_SYSID = 191  # the planner's own MAVLink id (a ground station; a mission is 190)


class LossWatch:
    """Loss of vehicles from their telemetry (module docstring).

    Parameters
    ----------
    system_ids : mapping
        Vehicle body name -> MAVLink system id.
    battery_min, silence_s : float
        Thresholds of rules 3 and 5.
    """

    def __init__(self, system_ids: Mapping[str, int], battery_min: float = BATTERY_MIN,
                 silence_s: float = SILENCE_S) -> None:
        self.clients = {name: VehicleClient(sysid, system_id=PLANNER_SYSID, telemetry=(Battery,))
                        for name, sysid in system_ids.items()}
        self.battery_min, self.silence_us = battery_min, round(silence_s * 1e6)
        self.was_armed: set[str] = set()
        self.last_beat_us = {name: 0 for name in system_ids}
        self.lost: dict[str, str] = {}

    @property
    def keys(self) -> dict[str, None]:
        """The ``mav/<sysid>/out`` keys it reads, raw frames (the SDK's ``subscribes``)."""
        return {c.out_key: None for c in self.clients.values()}

    def observe(self, inbox, t_us: int, done: Iterable[str] = ()) -> dict[str, str]:
        """Feed this step's frames; the vehicles newly lost, name -> reason. ``done``: the
        vehicles whose phase is done (rule 4 spares them)."""
        done = set(done)
        new: dict[str, str] = {}
        for name, client in self.clients.items():
            values = client.receive(inbox.payload(client.out_key), t_us)
            if name in self.lost:
                continue
            reason = self._reason(name, client, values, t_us, done)
            if reason:
                self.lost[name] = new[name] = reason
        return new

    def _reason(self, name: str, client: VehicleClient, values, t_us: int, done: set) -> str:
        t_s = t_us * 1e-6
        for value in values:
            if isinstance(value, Heartbeat):
                self.last_beat_us[name] = t_us
                mode = value.mode.name if value.mode is not None else "unknown mode"
                if value.system_status in CRITICAL_STATES:
                    return f"HEARTBEAT {CRITICAL_STATES[value.system_status]} ({mode}) at {t_s:.2f} s"
                if value.armed:
                    self.was_armed.add(name)
                elif name in self.was_armed and name not in done:
                    return f"HEARTBEAT disarmed ({mode}) before its phase was done, at {t_s:.2f} s"
            elif isinstance(value, StatusText) and "failsafe" in value.text.lower():
                return f"STATUSTEXT {value.text!r} at {t_s:.2f} s"
            elif isinstance(value, Battery) and value.remaining <= self.battery_min:  # NaN: not modelled
                return (f"SYS_STATUS battery {value.remaining:.0%} <= {self.battery_min:.0%} "
                        f"at {t_s:.2f} s")
        if t_us - self.last_beat_us[name] > self.silence_us:
            return f"no HEARTBEAT for {(t_us - self.last_beat_us[name]) * 1e-6:.1f} s at {t_s:.2f} s"
        return ""
