"""MAVLink mission protocol of a vehicle endpoint, as PX4 answers it (pure, sim time).

Upload (MISSION_COUNT -> MISSION_REQUEST_INT per item -> MISSION_ACK), download
(MISSION_REQUEST_LIST -> MISSION_COUNT, MISSION_REQUEST_INT -> MISSION_ITEM_INT), clear
(MISSION_CLEAR_ALL -> MISSION_ACK) and set-current (MISSION_SET_CURRENT -> MISSION_CURRENT)
for the three plan types PX4 stores: mission, geofence and rally points. It is only the
codec: the plans and the current item live in a :class:`PlanStore` (the navigator), read
and written in place. See https://mavlink.io/en/services/mission.html and docs/mavlink.md
"Missions".
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Protocol

from pymavlink.dialects.v20 import common as mavlink

MISSION, FENCE, RALLY = (mavlink.MAV_MISSION_TYPE_MISSION, mavlink.MAV_MISSION_TYPE_FENCE,
                         mavlink.MAV_MISSION_TYPE_RALLY)
ALL_TYPES = mavlink.MAV_MISSION_TYPE_ALL
MAX_ITEMS = {MISSION: 500, FENCE: 64, RALLY: 16}
# commands a plan of each type may hold (what the vehicle's navigator executes)
NAV_COMMANDS = {
    MISSION: (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_UNLIM,
              mavlink.MAV_CMD_NAV_LOITER_TIME, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
              mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_TAKEOFF,
              mavlink.MAV_CMD_DO_CHANGE_SPEED),
    FENCE: (mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
            mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT),
    RALLY: (mavlink.MAV_CMD_NAV_RALLY_POINT,),
}
GLOBAL_FRAMES = (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT,
                 mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
_DO_COMMANDS = (mavlink.MAV_CMD_DO_CHANGE_SPEED,)
RETRY_US = 500_000  # an unanswered MISSION_REQUEST_INT is sent again after this (sim time)
RETRIES = 5


@dataclasses.dataclass(frozen=True)
class MissionItem:
    """One stored plan item, as MISSION_ITEM_INT carries it (x, y: deg * 1e7 in global frames)."""

    seq: int
    frame: int
    command: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int

    @property
    def relative_alt(self) -> bool:
        """Whether z is above home (else above mean sea level)."""
        return self.frame in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                              mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


def item_problem(item: MissionItem) -> int | None:
    """MAV_MISSION_RESULT refusing ``item``, or None when the navigator can execute it."""
    if item.command not in NAV_COMMANDS[item.mission_type]:
        return mavlink.MAV_MISSION_UNSUPPORTED
    if item.command in _DO_COMMANDS:
        if item.frame not in GLOBAL_FRAMES + (mavlink.MAV_FRAME_MISSION,):
            return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
        return None
    if item.frame not in GLOBAL_FRAMES:
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    if item.command == mavlink.MAV_CMD_NAV_TAKEOFF or item.command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        position_needed = False
    else:
        position_needed = True
    if position_needed and not -900_000_000 <= item.x <= 900_000_000:
        return mavlink.MAV_MISSION_INVALID_PARAM5_X
    if position_needed and not -1_800_000_000 <= item.y <= 1_800_000_000:
        return mavlink.MAV_MISSION_INVALID_PARAM6_Y
    if item.command != mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH and not math.isfinite(item.z):
        return mavlink.MAV_MISSION_INVALID_PARAM7
    for value, code in ((item.param1, mavlink.MAV_MISSION_INVALID_PARAM1),
                        (item.param2, mavlink.MAV_MISSION_INVALID_PARAM2)):
        if not math.isnan(value) and not math.isfinite(value):
            return code
    return None


def _from_message(msg: mavlink.MAVLink_message, mission_type: int) -> MissionItem:
    if msg.get_type() == "MISSION_ITEM":  # float lat/lon (deprecated): as PX4, take it too
        x = int(round(msg.x * 1e7)) if math.isfinite(msg.x) else 2**31 - 1
        y = int(round(msg.y * 1e7)) if math.isfinite(msg.y) else 2**31 - 1
    else:
        x, y = int(msg.x), int(msg.y)
    return MissionItem(int(msg.seq), int(msg.frame), int(msg.command), int(msg.autocontinue),
                       float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4),
                       x, y, float(msg.z), mission_type)


class PlanStore(Protocol):
    """Where the plans live (the navigator): ``plans`` maps mission_type to its items."""

    plans: dict[int, list[MissionItem]]
    current: int

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current mission item; False when out of the plan."""


@dataclasses.dataclass
class _Upload:
    partner: tuple[int, int]
    mission_type: int
    count: int
    items: list[MissionItem]
    last_request_us: int
    retries: int = 0


class MissionProtocol:
    """Plan storage and the mission micro-service of one vehicle.

    Parameters
    ----------
    store : PlanStore
        Holds the plans and the current item (the navigator).
    send : callable
        Queues one outgoing pymavlink message (the endpoint's ``send``).
    statustext : callable
        ``statustext(severity, text)`` of the endpoint.
    on_mission_changed : callable
        Called with no argument when a new mission plan (type MISSION) was stored or cleared.
    on_plan_changed : callable, optional
        Called with the mission_type when a fence or rally plan was stored or cleared.

    """

    def __init__(self, store: PlanStore, send: Callable, statustext: Callable, on_mission_changed: Callable,
                 on_plan_changed: Callable[[int], None] | None = None) -> None:
        self._store = store
        self._send = send
        self._statustext = statustext
        self._changed = on_mission_changed
        self._plan_changed = on_plan_changed or (lambda mission_type: None)
        self._upload: _Upload | None = None

    @property
    def plans(self) -> dict[int, list[MissionItem]]:
        """mission_type -> list of MissionItem: the store's plans."""
        return self._store.plans

    @property
    def mission(self) -> list[MissionItem]:
        """The stored mission plan."""
        return self._store.plans[MISSION]

    @property
    def current(self) -> int:
        """Current mission item (MISSION_CURRENT.seq), the store's."""
        return self._store.current

    # --- outgoing ----------------------------------------------------------------------
    def _ack(self, partner: tuple[int, int], result: int, mission_type: int) -> None:
        self._send(mavlink.MAVLink_mission_ack_message(partner[0], partner[1], result, mission_type))

    def current_message(self, mission_state: int | None = None) -> mavlink.MAVLink_message:
        """MISSION_CURRENT with the current item and the plan size."""
        total = len(self.mission)
        if mission_state is None:
            mission_state = (mavlink.MISSION_STATE_NO_MISSION if total == 0
                             else mavlink.MISSION_STATE_NOT_STARTED)
        return mavlink.MAVLink_mission_current_message(self.current, total, mission_state, 0)

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current item (MISSION_CURRENT sent); False when out of range."""
        if not self._store.set_current(seq):
            return False
        self._send(self.current_message())
        return True

    # --- incoming ----------------------------------------------------------------------
    def handle(self, msg: mavlink.MAVLink_message, kind: str, t_us: int) -> None:
        """Any MISSION_* message addressed to this vehicle."""
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = int(getattr(msg, "mission_type", MISSION))
        if kind == "MISSION_SET_CURRENT":
            if not self.set_current(int(msg.seq)):
                self._statustext(mavlink.MAV_SEVERITY_WARNING, f"Mission set current: seq {msg.seq} out of range")
                self._send(self.current_message())
            return
        if kind == "MISSION_ACK":  # the end of a download: nothing to keep
            return
        if mission_type == ALL_TYPES and kind == "MISSION_CLEAR_ALL":
            for plan in self.plans.values():
                plan.clear()
            self._cleared(partner, ALL_TYPES)
            return
        if mission_type not in self.plans:
            self._ack(partner, mavlink.MAV_MISSION_UNSUPPORTED, mission_type)
            return
        if kind == "MISSION_COUNT":
            self._count(partner, int(msg.count), mission_type, t_us)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._item(partner, msg, mission_type, t_us)
        elif kind == "MISSION_REQUEST_LIST":
            self._send(mavlink.MAVLink_mission_count_message(
                partner[0], partner[1], len(self.plans[mission_type]), mission_type))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._send_item(partner, int(msg.seq), mission_type, kind == "MISSION_REQUEST")
        elif kind == "MISSION_CLEAR_ALL":
            self.plans[mission_type].clear()
            self._cleared(partner, mission_type)

    def _cleared(self, partner: tuple[int, int], mission_type: int) -> None:
        self._upload = None
        self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, mission_type)
        for other in (FENCE, RALLY):
            if mission_type in (other, ALL_TYPES):
                self._plan_changed(other)
        if mission_type in (MISSION, ALL_TYPES):
            self._store.current = 0
            self._changed()
            self._send(self.current_message())

    def _count(self, partner, count: int, mission_type: int, t_us: int) -> None:
        if count > MAX_ITEMS[mission_type]:
            self._ack(partner, mavlink.MAV_MISSION_NO_SPACE, mission_type)
            return
        if count == 0:
            self.plans[mission_type].clear()
            self._cleared(partner, mission_type)
            return
        self._upload = _Upload(partner, mission_type, count, [], t_us)
        self._request(0)

    def _request(self, seq: int) -> None:
        up = self._upload
        self._send(mavlink.MAVLink_mission_request_int_message(up.partner[0], up.partner[1], seq,
                                                                up.mission_type))

    def _item(self, partner, msg, mission_type: int, t_us: int) -> None:
        up = self._upload
        if up is None or partner != up.partner or mission_type != up.mission_type:
            self._ack(partner, mavlink.MAV_MISSION_DENIED if up is not None else mavlink.MAV_MISSION_ERROR,
                      mission_type)
            return
        expected = len(up.items)
        if int(msg.seq) != expected:  # a duplicate or a skip: ask again for the one we need
            self._request(expected)
            up.last_request_us = t_us
            return
        item = _from_message(msg, mission_type)
        problem = item_problem(item)
        if problem is not None:
            self._upload = None
            self._statustext(mavlink.MAV_SEVERITY_CRITICAL,
                             f"Mission item {item.seq} refused: command {item.command} frame {item.frame}")
            self._ack(partner, problem, mission_type)
            return
        up.items.append(item)
        up.last_request_us, up.retries = t_us, 0
        if len(up.items) < up.count:
            self._request(len(up.items))
            return
        self.plans[mission_type] = up.items
        self._upload = None
        self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, mission_type)
        if mission_type != MISSION:
            self._plan_changed(mission_type)
        if mission_type == MISSION:
            self._store.current = 0
            self._changed()
            self._send(self.current_message())

    def _send_item(self, partner, seq: int, mission_type: int, as_float: bool) -> None:
        plan = self.plans[mission_type]
        if not 0 <= seq < len(plan):
            self._ack(partner, mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type)
            return
        it = plan[seq]
        current = int(mission_type == MISSION and seq == self.current)
        if as_float:
            self._send(mavlink.MAVLink_mission_item_message(
                partner[0], partner[1], seq, it.frame, it.command, current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x * 1e-7, it.y * 1e-7, it.z, mission_type))
        else:
            self._send(mavlink.MAVLink_mission_item_int_message(
                partner[0], partner[1], seq, it.frame, it.command, current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, mission_type))

    def tick(self, t_us: int) -> None:
        """Ask again for an item that did not come; give up after RETRIES (sim time)."""
        up = self._upload
        if up is None or t_us - up.last_request_us < RETRY_US:
            return
        if up.retries >= RETRIES:
            self._upload = None
            self._statustext(mavlink.MAV_SEVERITY_CRITICAL, "Mission upload timed out")
            self._ack(up.partner, mavlink.MAV_MISSION_OPERATION_CANCELLED, up.mission_type)
            return
        up.retries += 1
        up.last_request_us = t_us
        self._request(len(up.items))
