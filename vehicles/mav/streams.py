"""Message-rate scheduling on simulated time (MAV_CMD_SET_MESSAGE_INTERVAL semantics)."""

from __future__ import annotations

from collections.abc import Mapping

from pymavlink.dialects.v20 import common as mavlink

# Streams the endpoint can produce, in emission order within one step.
STREAM_NAMES = ("HEARTBEAT", "SYS_STATUS", "EXTENDED_SYS_STATE", "ATTITUDE",
                "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT",
                "HIGHRES_IMU", "ATTITUDE_TARGET", "GPS_RAW_INT", "VFR_HUD", "HOME_POSITION")
STREAM_IDS = {name: getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for name in STREAM_NAMES}


def interval_us(rate_hz: float) -> int:
    """Emission interval, integer us, of a rate in Hz (0 = disabled -> 0)."""
    return 0 if rate_hz <= 0.0 else max(1, int(round(1e6 / rate_hz)))


class StreamScheduler:
    """Which streams are due at a sim time; intervals in integer microseconds.

    A stream is due when ``t_us >= next_due``; it is then rescheduled one interval later
    (or one interval after ``t_us`` if it fell behind), so rates faster than the caller's
    step degrade to one message per step instead of bursting.

    Parameters
    ----------
    default_rates_hz : mapping
        Stream name -> default rate, Hz; names outside STREAM_NAMES are rejected.
    """

    def __init__(self, default_rates_hz: Mapping[str, float]) -> None:
        unknown = set(default_rates_hz) - set(STREAM_NAMES)
        if unknown:
            raise ValueError(f"unknown streams {sorted(unknown)}")
        self._default = {name: interval_us(default_rates_hz.get(name, 0.0))
                         for name in STREAM_NAMES}
        self._interval = dict(self._default)
        self._next_due = {name: 0 for name in STREAM_NAMES}

    def due(self, t_us: int) -> list[str]:
        """Names of the streams to emit at ``t_us``, in STREAM_NAMES order."""
        names = []
        for name in STREAM_NAMES:
            period = self._interval[name]
            if period > 0 and t_us >= self._next_due[name]:
                names.append(name)
                nxt = self._next_due[name] + period
                self._next_due[name] = nxt if nxt > t_us else t_us + period
        return names

    def interval_of(self, message_id: int) -> int | None:
        """Current interval, us (0 = disabled), or None for a message that is no stream."""
        name = _name_of(message_id)
        return None if name is None else self._interval[name]

    def set_interval(self, message_id: int, requested_us: float, t_us: int) -> bool:
        """Apply SET_MESSAGE_INTERVAL param2 (-1 disable, 0 default, >0 interval, us).

        Returns False when ``message_id`` is not a stream or the interval is invalid.
        """
        name = _name_of(message_id)
        if name is None or not -1 <= requested_us <= 2**31 - 1:  # also refuses NaN
            return False
        if requested_us == -1:
            self._interval[name] = 0
        elif requested_us == 0:
            self._interval[name] = self._default[name]
        else:
            self._interval[name] = max(1, int(round(requested_us)))
        self._next_due[name] = t_us
        return True


def _name_of(message_id: int) -> str | None:
    for name, mid in STREAM_IDS.items():
        if mid == message_id:
            return name
    return None
